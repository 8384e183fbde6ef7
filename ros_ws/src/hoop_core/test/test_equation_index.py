"""The equation index of hoop_core.control: every name resolves, every docstring cites.

The index (the docstring of hoop_core.control) maps each numbered equation of the paper
to the code that implements it; these tests keep it from rotting when code moves.
"""

from __future__ import annotations

import importlib
import inspect
import re

import pytest

import hoop_core.control

PAPER_EQUATIONS = range(1, 47)  # the paper numbers its equations (1) to (46)
ENTRY = re.compile(r"^\((\d+)\)(?:-\((\d+)\))?\s+(.*)$")
DOTTED = re.compile(r"\bhoop_core(?:\.\w+)+")
# "(N)" or "(N)-(M)" not glued to a word: "5(4)" is no citation.
CITATION = re.compile(r"(?<![\w)])\((\d+)\)(?:-\((\d+)\))?")


def _cited(text: str) -> set[int]:
    """The equation numbers a text cites, ranges expanded."""
    numbers: set[int] = set()
    for first, last in CITATION.findall(text):
        numbers.update(range(int(first), int(last or first) + 1))
    return numbers


def _entries() -> list[tuple[tuple[int, ...], str]]:
    """(equation numbers, text) of each index entry, continuation lines included."""
    doc = inspect.getdoc(hoop_core.control)
    assert doc is not None and "Equation index" in doc
    entries: list[tuple[tuple[int, ...], str]] = []
    for line in doc.split("Equation index", 1)[1].splitlines():
        match = ENTRY.match(line)
        if match:
            first, last, text = match.groups()
            entries.append((tuple(range(int(first), int(last or first) + 1)), text))
        elif line.startswith(" ") and entries:
            numbers, text = entries[-1]
            entries[-1] = (numbers, f"{text} {line.strip()}")
    return entries


def _targets(text: str) -> list[str]:
    """The dotted names after '->' in an entry's text."""
    return DOTTED.findall(text.split("->", 1)[1]) if "->" in text else []


def _resolve(dotted: str) -> object:
    """The object a dotted path names: the longest importable module prefix, then getattr."""
    parts = dotted.split(".")
    for split in range(len(parts), 0, -1):
        try:
            obj = importlib.import_module(".".join(parts[:split]))
        except ModuleNotFoundError:
            continue
        for attribute in parts[split:]:
            obj = getattr(obj, attribute)
        return obj
    raise ImportError(f"no module in {dotted!r}")


def test_citation_parser() -> None:
    assert _cited("M_r (12), c_r (13) and (1)-(2); Dormand-Prince 5(4), shape (3,)") == {
        1, 2, 12, 13}
    assert _cited("(40)-(43)") == {40, 41, 42, 43}


def test_index_covers_every_equation_once_in_order() -> None:
    numbers = [n for entry_numbers, _ in _entries() for n in entry_numbers]
    assert numbers == list(PAPER_EQUATIONS)


def test_every_entry_names_code_or_says_why_not() -> None:
    for numbers, text in _entries():
        assert _targets(text) or "no code" in text, f"entry {numbers}: {text}"


def test_every_dotted_name_in_the_index_resolves() -> None:
    names = set(DOTTED.findall(inspect.getdoc(hoop_core.control)))
    assert len(names) > 30
    failures = []
    for name in sorted(names):
        try:
            _resolve(name)
        except (ImportError, AttributeError) as exc:
            failures.append(f"{name}: {exc}")
    assert not failures, "\n".join(failures)


@pytest.mark.parametrize(
    ("numbers", "name"),
    [(numbers, name) for numbers, text in _entries() for name in _targets(text)],
    ids=lambda value: value if isinstance(value, str) else f"eq{value[0]}",
)
def test_referenced_docstring_cites_its_equations(numbers: tuple[int, ...], name: str) -> None:
    doc = inspect.getdoc(_resolve(name)) or ""
    missing = set(numbers) - _cited(doc)
    assert not missing, f"{name}'s docstring does not cite {sorted(missing)}: {doc!r}"
