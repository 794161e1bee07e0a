"""Every command the README and docs/ show passes (tests/doc_blocks.py says how each is run).

Plain shell blocks run as they stand in a scratch folder holding a link to ``examples/``, so
their outputs land there; Python blocks run in a fresh interpreter there. The synopsis of
docs/cli.md names only flags the command line has, and docs/layout.md names every module.
"""

from __future__ import annotations

import itertools
import os
import re
import shlex
import subprocess
import sys
from pathlib import Path

import pytest
from doc_blocks import INSTALLS, ROOT, Block, blocks, experiment_commands

ALL = blocks()
BIN = Path(sys.executable).parent


def _by_tag(*tags: str) -> list[Block]:
    return [b for b in ALL if b.tag.split(" ")[0] in tags]


def _ids(block: Block) -> str:
    return block.name


@pytest.fixture
def scratch(tmp_path: Path) -> Path:
    (tmp_path / "examples").symlink_to(ROOT / "examples")
    return tmp_path


def _env() -> dict[str, str]:
    return dict(
        os.environ,
        MPLBACKEND="Agg",
        FREEMESH_TRACKING="0",
        PATH=f"{BIN}{os.pathsep}{os.environ.get('PATH', '')}",
    )


def test_every_block_is_shell_python_or_output_and_its_tag_is_known():
    known = {"", "install", "experiment", "compose", "help", "covered-by"}
    assert ALL, "no code blocks found"
    for b in ALL:
        assert b.lang in ("sh", "python", "text"), f"{b.name}: a ```{b.lang} block"
        assert b.tag.split(" ")[0] in known, f"{b.name}: unknown tag {b.tag!r}"


def test_the_readme_opens_with_the_newcomers_path():
    # The first screen (about 45 lines): install, a first mesh of a shipped example, the quick
    # experiment.
    first = "\n".join((ROOT / "README.md").read_text().splitlines()[:45])
    for shown in ("pip install -e .", "freemesh mesh examples/", "dvc exp run", "profile=quick"):
        assert shown in first, f"the README's first screen lacks {shown!r}"


def test_the_readme_stays_short():
    words = len((ROOT / "README.md").read_text().split())
    assert words <= 1600, f"README.md has {words} words; move detail to docs/"


@pytest.mark.parametrize("block", [b for b in ALL if b.tag == "" and b.lang == "sh"], ids=_ids)
def test_shell_block_runs(block: Block, scratch: Path):
    for cmd in block.commands():
        done = subprocess.run(
            ["bash", "-euo", "pipefail", "-c", cmd],
            cwd=scratch,
            env=_env(),
            capture_output=True,
            text=True,
            timeout=600,
        )
        assert done.returncode == 0, f"{block.name}: {cmd}\n{done.stdout[-2000:]}{done.stderr}"


@pytest.mark.parametrize("block", [b for b in ALL if b.lang == "python"], ids=_ids)
def test_python_block_runs(block: Block, scratch: Path):
    done = subprocess.run(
        [sys.executable, "-c", block.body],
        cwd=scratch,
        env=_env(),
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert done.returncode == 0, f"{block.name}\n{done.stdout[-2000:]}{done.stderr[-3000:]}"


@pytest.mark.parametrize("block", _by_tag("install"), ids=_ids)
def test_install_blocks_are_the_two_commands(block: Block):
    for cmd in block.commands():
        assert cmd in INSTALLS, f"{block.name}: {cmd!r} is not one of the README's commands"
    ci = (ROOT / ".ci" / "run").read_text().strip().splitlines()[-1]
    assert ci == INSTALLS[-1], ".ci/run must run exactly the README's test command"


def test_the_readme_shows_both_commands_and_the_experiments():
    shown = {c for b in _by_tag("install") if b.path.name == "README.md" for c in b.commands()}
    assert set(INSTALLS) <= shown
    cmds = experiment_commands()
    assert any(c.startswith("dvc exp run") for c in cmds)
    assert any(c.startswith(("dvc exp show", "dvc exp diff")) for c in cmds)


@pytest.mark.parametrize("block", _by_tag("covered-by"), ids=_ids)
def test_covered_blocks_name_a_test_that_exists(block: Block):
    target = block.tag.split(" ", 1)[1].strip()
    path, _, name = target.partition("::")
    source = (ROOT / path).read_text()
    if name:
        assert re.search(rf"^def {re.escape(name)}\(", source, re.M), f"{block.name}: no {target}"


def _jobs(args: list[str]) -> list[list[str]]:
    """The override lists of every job a Hydra multirun of ``args`` would start."""
    from hydra.core.override_parser.overrides_parser import OverridesParser

    parsed = OverridesParser.create().parse_overrides([a for a in args if a != "-m"])
    choices = []
    for o in parsed:
        key = o.get_key_element()
        if o.is_sweep_override():
            choices.append([f"{key}={v}" for v in o.sweep_string_iterator()])
        else:
            choices.append([o.input_line])
    return [list(job) for job in itertools.product(*choices)]


def _overrides(cmd: str) -> list[list[str]]:
    words = shlex.split(cmd)
    if words[:3] == ["dvc", "exp", "run"]:
        sets = [words[i + 1] for i, w in enumerate(words) if w in ("-S", "--set-param")]
        return [sets]
    if words[:3] == ["python", "-m", "freemesh.pipeline.sweep"]:
        return _jobs(words[3:])
    raise AssertionError(f"a compose block shows {cmd!r}: not an experiment nor a sweep")


@pytest.mark.parametrize("block", _by_tag("compose"), ids=_ids)
def test_long_runs_compose_and_validate(block: Block):
    from freemesh.pipeline.config import compose

    for cmd in block.commands():
        jobs = _overrides(cmd)
        assert jobs and all(jobs)
        for job in jobs:
            compose(job, ROOT / "conf")  # raises on an unknown key or a wrong value


@pytest.mark.parametrize("block", _by_tag("help"), ids=_ids)
def test_benchmarks_parse_their_arguments(block: Block):
    for cmd in block.commands():
        words = shlex.split(cmd)
        assert words[0] == "python" and words[1].startswith("benchmarks/"), cmd
        done = subprocess.run(
            [sys.executable, words[1], *words[2:], "--help"],
            cwd=ROOT,
            env=_env(),
            capture_output=True,
            text=True,
            timeout=120,
        )
        assert done.returncode == 0 and "usage" in done.stdout, f"{cmd}\n{done.stderr[-2000:]}"


def _synopsis() -> list[str]:
    text = (ROOT / "docs" / "cli.md").read_text()
    return [ln.strip() for ln in text.splitlines() if ln.startswith("    freemesh ")]


@pytest.mark.parametrize("line", _synopsis())
def test_the_synopsis_names_only_real_flags(line: str):
    sub = line.split()[1]
    done = subprocess.run(
        [str(BIN / "freemesh"), sub, "--help"], capture_output=True, text=True, env=_env()
    )
    assert done.returncode == 0, done.stderr
    for flag in set(re.findall(r"(?<![\w-])(--?[a-z][\w-]*)", line)):
        assert re.search(rf"(?<![\w-]){re.escape(flag)}\b", done.stdout), f"{sub}: no {flag}"


def test_the_api_page_shows_the_real_signature():
    import inspect

    import freemesh

    text = (ROOT / "docs" / "api.md").read_text()
    shown = re.search(r"^    (freemesh\.mesh\(.*?\)) -> freemesh\.Mesh$", text, re.M | re.S)
    assert shown, "docs/api.md shows no signature of freemesh.mesh"
    params = inspect.signature(freemesh.mesh).parameters.values()
    real = ", ".join(
        ("*, " if p.kind is p.KEYWORD_ONLY and i == first_kw else "")
        + (p.name if p.default is p.empty else f"{p.name}={p.default!r}")
        for first_kw in [next(i for i, p in enumerate(params) if p.kind is p.KEYWORD_ONLY)]
        for i, p in enumerate(params)
    )
    assert " ".join(shown[1].split()) == f"freemesh.mesh({real})"


def test_the_layout_names_every_module():
    layout = (ROOT / "docs" / "layout.md").read_text()
    package = ROOT / "src" / "freemesh"
    missing = [
        str(p.relative_to(package))
        for p in sorted(package.rglob("*.py"))
        if p.name != "__init__.py"
        and not re.search(rf"(?<![\w.]){re.escape(p.name)}", layout)
    ]
    assert not missing, f"docs/layout.md does not name {missing}"
