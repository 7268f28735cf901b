"""Category builders grouped by family; importing this package registers them all."""

from . import cookware, cutlery, household, tools, utensils, vessels  # noqa: F401
