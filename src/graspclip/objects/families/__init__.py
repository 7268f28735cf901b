"""Category builders grouped by family; importing this package registers them all."""

from . import containers, cutlery, tools  # noqa: F401
