"""The code blocks of the README and docs/, as the tests that run them see them.

A block is fenced: ```sh or ```python to run, ```text for an output shown. An HTML comment on
the line before it says how the tests check it (nothing said: it is run as it stands, from a
scratch folder that sees the repository's ``examples/``):

``<!-- doc: install -->``
    an installing command, each exactly one of :data:`INSTALLS` (``.ci/run`` runs them);
``<!-- doc: experiment -->``
    the README's quick experiments, run in a fresh clone by ``tests/test_pipeline.py``;
``<!-- doc: compose -->``
    a pipeline run of many minutes: every job it would start is composed by Hydra and
    validated against the schema, and nothing runs;
``<!-- doc: help -->``
    a benchmark of minutes to hours: run with ``--help``;
``<!-- doc: covered-by tests/FILE.py::TEST -->``
    run by that test (which must exist).
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
DOCS = (ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md")))

#: The installing commands the docs may show: the README's two commands and their first half.
INSTALLS = (
    "pip install -e .",
    "pip install -e . && dvc repro",
    "pip install -e '.[test]' && ruff check . && python -m pytest",
)

_BLOCK = re.compile(
    r"(?:^<!-- doc: (?P<tag>[^>]*?) -->\n)?^```(?P<lang>[a-z]*)\n(?P<body>.*?)^```$", re.M | re.S
)


@dataclass(frozen=True)
class Block:
    path: Path
    line: int
    lang: str
    tag: str
    body: str

    @property
    def name(self) -> str:
        return f"{self.path.relative_to(ROOT)}:{self.line}"

    def commands(self) -> list[str]:
        """The block's shell commands, one per line, comments and blank lines left out."""
        lines = (line.split(" #")[0].strip() for line in self.body.splitlines())
        return [line for line in lines if line and not line.startswith("#")]


def blocks(paths: tuple[Path, ...] = DOCS) -> list[Block]:
    found = []
    for path in paths:
        text = path.read_text()
        for m in _BLOCK.finditer(text):
            line = text.count("\n", 0, m.start("lang")) + 1
            found.append(Block(path, line, m["lang"], (m["tag"] or "").strip(), m["body"]))
    return found


def experiment_commands() -> list[str]:
    """The README's experiment commands, in the order it first shows each (its opening screen
    shows the first experiment again further down: it runs once)."""
    readme = [b for b in blocks((ROOT / "README.md",)) if b.tag == "experiment"]
    return list(dict.fromkeys(cmd for b in readme for cmd in b.commands()))
