"""Reading and validating the ontology's YAML files (one loader, cached).

Every check raises :class:`~graspclip.errors.GraspclipError` naming the file and the
offending entry, so a broken edit to the data fails at load time, not deep in training.
"""

from __future__ import annotations

import re
import string
from functools import lru_cache
from pathlib import Path
from types import MappingProxyType
from typing import Any

import yaml

from ..errors import GraspclipError
from .model import (
    DEFAULT_USE,
    HANDOVER,
    OBJECT,
    SLOTS,
    TASK_ONLY,
    TASK_SLOTS,
    TEMPLATE_KINDS,
    Category,
    Ontology,
    Task,
    Template,
    closest,
)

PACKAGE_DIR = Path(__file__).resolve().parent
CATEGORIES_FILE, TASKS_FILE = "categories.yaml", "tasks.yaml"
AFFORDANCES_FILE, TEMPLATES_FILE = "affordances.yaml", "templates.yaml"

# The sizes of the paper's dataset; a count that drifts means an entry was lost or doubled.
EXPECTED_CATEGORIES = 28
EXPECTED_TASKS = 38
EXPECTED_TEMPLATES = 106
# A task afforded by one category only cannot test category-level generalisation.
MIN_CATEGORIES_PER_TASK = 2
TEXT_END = (".", "?", "!")
OBJECT_SLOTS = ("it",)  # what a task's objects may contain
TEMPLATE_KEYS = ("id", "kind", "base", "text")


class _File:
    """One YAML file being validated: knows its name for every error message."""

    def __init__(self, directory: Path, name: str) -> None:
        self.path = directory / name

    def fail(self, message: str) -> GraspclipError:
        return GraspclipError(f"{self.path}: {message}")

    def read(self, key: str) -> Any:
        """The value under the top-level ``key``."""
        if not self.path.is_file():
            raise self.fail("ontology file not found")
        try:
            data = yaml.safe_load(self.path.read_text(encoding="utf-8"))
        except yaml.YAMLError as exc:
            raise self.fail(f"not valid YAML: {exc}") from exc
        if not isinstance(data, dict) or key not in data:
            raise self.fail(f"expected a mapping with the top-level key {key!r}")
        return data[key]

    def mapping(
        self, value: Any, where: str, required: tuple[str, ...] = (), optional: tuple[str, ...] = ()
    ) -> dict:
        """``value`` as a mapping with exactly the given keys (catches typos in key names)."""
        if not isinstance(value, dict):
            raise self.fail(f"{where}: expected a mapping, got {value!r}")
        if required or optional:
            missing = [k for k in required if k not in value]
            unknown = [k for k in value if k not in required + optional]
            if missing:
                raise self.fail(f"{where}: missing {', '.join(missing)}")
            if unknown:
                hint = closest(str(unknown[0]), required + optional)
                raise self.fail(f"{where}: unknown key {unknown[0]!r}{hint}")
        return value

    def strings(self, value: Any, where: str, allow_empty: bool = False) -> tuple[str, ...]:
        """``value`` as a list of distinct non-empty strings."""
        if not isinstance(value, list) or not all(isinstance(v, str) and v.strip() for v in value):
            raise self.fail(f"{where}: expected a list of non-empty strings, got {value!r}")
        if not value and not allow_empty:
            raise self.fail(f"{where}: must not be empty")
        duplicates = sorted({v for v in value if value.count(v) > 1})
        if duplicates:
            raise self.fail(f"{where}: duplicate {duplicates[0]!r}")
        return tuple(value)

    def string(self, value: Any, where: str) -> str:
        if not isinstance(value, str) or not value.strip():
            raise self.fail(f"{where}: expected a non-empty string, got {value!r}")
        return value

    def count(self, items: Any, expected: int, what: str) -> None:
        if len(items) != expected:
            raise self.fail(f"expected {expected} {what}, found {len(items)}")

    def slots(self, text: str, where: str, allowed: tuple[str, ...]) -> set[str]:
        """The ``{slot}`` names in ``text``; each must be one of ``allowed``."""
        try:
            fields = list(string.Formatter().parse(text))
        except ValueError as exc:
            raise self.fail(f"{where}: malformed braces in {text!r}: {exc}") from exc
        names = {name for _, name, spec, conv in fields if name is not None}
        for _, name, spec, conv in fields:
            if name is not None and (name not in allowed or spec or conv):
                raise self.fail(
                    f"{where}: unknown slot {{{name}}} in {text!r}; allowed: "
                    + ", ".join(f"{{{a}}}" for a in allowed)
                )
        return names


def _categories(directory: Path) -> tuple[tuple[str, ...], dict[str, Category]]:
    f = _File(directory, CATEGORIES_FILE)
    parts = f.strings(f.read("parts"), "parts")
    raw = f.mapping(f.read("categories"), "categories")
    categories: dict[str, Category] = {}
    for name, entry in raw.items():
        where = f"category {name!r}"
        entry = f.mapping(entry, where, required=("parts",), optional=("display", "synonyms", "plural"))
        cat_parts = f.strings(entry["parts"], f"{where} parts")
        for part in cat_parts:
            if part not in parts:
                raise f.fail(f"{where}: unknown part {part!r}{closest(part, parts)}")
        plural = entry.get("plural", False)
        if not isinstance(plural, bool):
            raise f.fail(f"{where}: plural must be true or false, got {plural!r}")
        categories[name] = Category(
            name=name,
            parts=cat_parts,
            display=f.string(entry.get("display", name.replace("_", " ")), f"{where} display"),
            synonyms=f.strings(entry.get("synonyms", []), f"{where} synonyms", allow_empty=True),
            plural=plural,
        )
    f.count(categories, EXPECTED_CATEGORIES, "categories")
    unused = [p for p in parts if not any(p in c.parts for c in categories.values())]
    if unused:
        raise f.fail(f"part {unused[0]!r} belongs to no category")
    return parts, categories


def _tasks(directory: Path) -> dict[str, Task]:
    f = _File(directory, TASKS_FILE)
    raw = f.mapping(f.read("tasks"), "tasks")
    tasks: dict[str, Task] = {}
    for name, entry in raw.items():
        where = f"task {name!r}"
        entry = f.mapping(entry, where, required=("verb", "ing", "objects"), optional=("use",))
        objects = f.strings(entry["objects"], f"{where} objects")
        for obj in objects:
            f.slots(obj, f"{where} object", OBJECT_SLOTS)
        tasks[name] = Task(
            name=name,
            verb=f.string(entry["verb"], f"{where} verb"),
            ing=f.string(entry["ing"], f"{where} ing"),
            objects=objects,
            use=f.string(entry.get("use", DEFAULT_USE), f"{where} use"),
        )
    f.count(tasks, EXPECTED_TASKS, "tasks")
    if HANDOVER not in tasks:
        raise f.fail(f"the task {HANDOVER!r} is missing")
    return tasks


def _affordances(
    directory: Path, categories: dict[str, Category], tasks: dict[str, Task]
) -> dict[str, dict[str, tuple[str, ...]]]:
    f = _File(directory, AFFORDANCES_FILE)
    raw = f.mapping(f.read("affordances"), "affordances")
    for name in raw:
        if name not in categories:
            raise f.fail(f"unknown category {name!r}{closest(str(name), list(categories))}")
    table: dict[str, dict[str, tuple[str, ...]]] = {}
    for name, cat in categories.items():
        if name not in raw:
            raise f.fail(f"category {name!r} has no entry")
        entry = f.mapping(raw[name], f"category {name!r}")
        row: dict[str, tuple[str, ...]] = {}
        for task, parts in entry.items():
            where = f"{name} -> {task}"
            if task not in tasks:
                raise f.fail(f"{where}: unknown task {task!r}{closest(str(task), list(tasks))}")
            row[task] = f.strings(parts, where)
            for part in row[task]:
                if part not in cat.parts:
                    raise f.fail(f"{where}: {name!r} has no part {part!r}; its parts: {', '.join(cat.parts)}")
        if HANDOVER not in row:
            raise f.fail(f"category {name!r} must afford {HANDOVER!r}")
        table[name] = row
    for task in tasks:
        users = [c for c in categories if task in table[c]]
        if len(users) < MIN_CATEGORIES_PER_TASK:
            raise f.fail(
                f"task {task!r} is afforded by {len(users)} categor{'y' if len(users) == 1 else 'ies'} "
                f"({', '.join(users) or 'none'}); each task needs at least {MIN_CATEGORIES_PER_TASK}"
            )
        _check_objects_name_no_user(directory, tasks[task], [categories[c] for c in users])
    return table


def _check_objects_name_no_user(directory: Path, task: Task, users: list[Category]) -> None:
    """A task's objects must not name a tool that does the task ("serve the ladle")."""
    for obj in task.objects:
        for cat in users:
            for noun in cat.names:
                if re.search(rf"\b{re.escape(noun)}\b", obj, flags=re.IGNORECASE):
                    raise _File(directory, TASKS_FILE).fail(
                        f"task {task.name!r} object {obj!r} names {noun!r}, a tool that affords the task"
                    )


def _templates(directory: Path) -> tuple[Template, ...]:
    f = _File(directory, TEMPLATES_FILE)
    raw = f.read("templates")
    if not isinstance(raw, list):
        raise f.fail("templates: expected a list")
    templates: dict[str, Template] = {}
    for i, entry in enumerate(raw):
        entry = f.mapping(entry, f"template #{i}", required=TEMPLATE_KEYS, optional=("heldout",))
        tid = f.string(entry["id"], f"template #{i} id")
        where = f"template {tid!r}"
        if tid in templates:
            raise f.fail(f"duplicate template id {tid!r}")
        kind, heldout = entry["kind"], entry.get("heldout", False)
        text, base = f.string(entry["text"], f"{where} text"), f.string(entry["base"], f"{where} base")
        if kind not in TEMPLATE_KINDS:
            raise f.fail(f"{where}: kind must be one of {', '.join(TEMPLATE_KINDS)}, got {kind!r}")
        if not isinstance(heldout, bool):
            raise f.fail(f"{where}: heldout must be true or false, got {heldout!r}")
        _check_text(f, where, kind, text)
        templates[tid] = Template(id=tid, kind=kind, text=text, base=base, heldout=heldout)
    for t in templates.values():
        base = templates.get(t.base)
        if base is None or base.base != base.id:
            raise f.fail(f"template {t.id!r}: {t.base!r} is not a base template (one whose base is itself)")
        if base.kind != t.kind:
            raise f.fail(f"template {t.id!r} is {t.kind} but its base {base.id!r} is {base.kind}")
    f.count(templates, EXPECTED_TEMPLATES, "templates")
    for kind in TEMPLATE_KINDS:
        for heldout in (False, True):
            if not any(t.kind == kind and t.heldout == heldout for t in templates.values()):
                raise f.fail(f"no {'held-out' if heldout else 'training'} templates of kind {kind!r}")
    return tuple(templates.values())


def _check_text(f: _File, where: str, kind: str, text: str) -> None:
    slots = f.slots(text, where, SLOTS)
    if not slots & set(TASK_SLOTS):
        wanted = " or ".join("{" + s + "}" for s in TASK_SLOTS)
        raise f.fail(f"{where}: needs a task slot ({wanted}): {text!r}")
    if kind == OBJECT and "obj" not in slots:
        raise f.fail(f"{where}: an {OBJECT} template needs the {{obj}} slot: {text!r}")
    if kind == TASK_ONLY and "obj" in slots:
        raise f.fail(f"{where}: a {TASK_ONLY} template must not name the object ({{obj}}): {text!r}")
    if not text.endswith(TEXT_END) or "  " in text or text != text.strip():
        raise f.fail(f"{where}: text must be trimmed, single-spaced and end with one of {' '.join(TEXT_END)}")


def load_ontology(directory: str | Path | None = None) -> Ontology:
    """The ontology from ``directory``'s YAML files (default: the package's own), cached."""
    return _load(Path(directory).resolve() if directory is not None else PACKAGE_DIR)


@lru_cache(maxsize=8)
def _load(directory: Path) -> Ontology:
    parts, categories = _categories(directory)
    tasks = _tasks(directory)
    table = _affordances(directory, categories, tasks)
    # Read-only views: the cached ontology is shared by every caller.
    return Ontology(
        categories=MappingProxyType(categories),
        parts=parts,
        tasks=MappingProxyType(tasks),
        affordance_table=MappingProxyType({c: MappingProxyType(row) for c, row in table.items()}),
        templates=_templates(directory),
    )
