"""The paper's Table I / III numbers (paper_numbers.yaml, with where they come from)."""

from __future__ import annotations

import functools
from dataclasses import dataclass
from importlib import resources

from ..errors import GraspclipError

PAPER_FILE = "paper_numbers.yaml"


@dataclass(frozen=True)
class PaperNumbers:
    source: str
    splits: tuple[str, ...]  # report split names, in the tables' column order
    tables: dict[str, dict[str, dict[str, float]]]  # table -> method -> split -> percent
    others: dict[str, dict]  # paper rows with no method here: numbers, note
    not_in_paper: dict[str, str]  # our methods without a paper row: why

    def number(self, method: str, split: str) -> float | None:
        for table in self.tables.values():
            if method in table:
                return table[method].get(split)
        return None


@functools.cache
def paper_numbers() -> PaperNumbers:
    import yaml

    text = resources.files("graspclip.benchmark").joinpath(PAPER_FILE).read_text(encoding="utf-8")
    try:
        d = yaml.safe_load(text)
        splits = tuple(d["splits"])
        tables = {t: {m: dict(zip(splits, map(float, row))) for m, row in rows.items()}
                  for t, rows in d["tables"].items()}
        return PaperNumbers(d["source"].strip(), splits, tables, dict(d.get("others") or {}),
                            dict(d.get("not_in_paper") or {}))
    except (KeyError, TypeError, ValueError, yaml.YAMLError) as exc:
        raise GraspclipError(f"graspclip's {PAPER_FILE} is malformed: {exc}") from exc
