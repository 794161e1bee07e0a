"""Hostile inputs against the contract (CONTRACTS.md): the regression suite of bad, huge,
degenerate and malicious files and command-line values.

Each case of :mod:`hostile_cases` runs the real command line (``python -m freemesh.cli``) in a
child process, in a directory of its own that is also its ``HOME`` and ``TMPDIR``, with a wall
time ceiling of 60 s and a memory ceiling of 2 GiB (the child's peak resident set, from
``os.wait4``; ``RLIMIT_AS`` of 6 GiB is only a safety net, since numba and LLVM reserve address
space). The contract then says:

* refused (exit 2): exactly one line on standard error, ``error: ...``, no ``warning:`` line,
  nothing on standard output, no file created anywhere in the directory;
* accepted (exit 0): standard error holds only ``warning:`` lines, the expected output exists
  and no other file appeared;
* always: no traceback, no ``internal error``, inputs byte-identical afterwards, no process
  left running, no terminal control character on standard error.

The cases run two at a time (``HOSTILE_JOBS``), before the first of them is reported; only the
selected ones run. The property tests at the end damage valid files at random (hypothesis, a
fixed 25 examples each) and call ``freemesh.cli.main`` in forks of one warm server process
(:func:`hostile_cases.serve`): as fast as calling it here, but a crash, a hang or a runaway
allocation of one example cannot take the test session with it.
"""

from __future__ import annotations

import contextlib
import ctypes
import hashlib
import json
import os
import resource
import signal
import stat
import subprocess
import sys
import tempfile
import threading
import time
from collections.abc import Iterator
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import hostile_cases as hc
import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

TIMEOUT_S = 60.0
MEMORY_CEILING_KIB = 2 * 1024 * 1024  # ru_maxrss is in KiB on Linux
ADDRESS_SPACE_LIMIT = 6 * 1024**3
JOBS = max(1, int(os.environ.get("HOSTILE_JOBS", "2")))

#: Caches that libraries keep in ``HOME`` (not FreeMesh's outputs): matplotlib's and ezdxf's
#: font lists, FLTK's preferences (Gmsh's ``initialize``). Anything else new is a finding.
LIBRARY_CACHES = (".cache/matplotlib", ".config/matplotlib", ".cache/ezdxf", ".fltk")

CASES = hc.all_cases()

# ---------------------------------------------------------------------------------------------
# Running the command line in a child process

_LIBC = ctypes.CDLL(None, use_errno=True)
_PR_CAPBSET_DROP = 24
_CAP_DAC_OVERRIDE, _CAP_DAC_READ_SEARCH, _CAP_FOWNER = 1, 2, 3
_SPAWN = threading.Lock()  # one fork at a time: preexec_fn runs between fork and exec

#: The child for ``signal_at_rename`` cases: the real command line, with os.replace / os.rename
#: sending the given signal to the process itself just before a file is renamed into the run's
#: directory (where the output's temporary file lives).
_SIGNAL_HOOK = """
import os, sys
sig, marker = int(sys.argv[1]), sys.argv[2]
real = {name: getattr(os, name) for name in ("replace", "rename")}
def hooked(name):
    def call(src, dst, *args, **kwargs):
        if os.path.abspath(os.fspath(dst)).startswith(os.getcwd() + os.sep):
            with open(marker, "a") as f:
                f.write(os.fspath(src) + "\\n")
            os.kill(os.getpid(), sig)
        return real[name](src, dst, *args, **kwargs)
    return call
for name in real:
    setattr(os, name, hooked(name))
from freemesh.cli import main
sys.exit(main(sys.argv[3:]))
"""


@dataclass(frozen=True)
class Result:
    code: int  # negative: killed by that signal
    stdout: str
    stderr: str
    seconds: float
    max_rss_kib: int
    timed_out: bool
    lingering: bool  # processes of the child's group still running after it ended

    def describe(self) -> str:
        return (
            f"exit {self.code} after {self.seconds:.1f} s, peak RSS {self.max_rss_kib // 1024} MiB"
            f"{', timed out' if self.timed_out else ''}; stderr: {_tail(self.stderr)!r}; "
            f"stdout: {_tail(self.stdout, 400)!r}"
        )


def _tail(text: str, n: int = 1200) -> str:
    return text if len(text) <= n else "..." + text[-n:]


def child_env(work: Path) -> dict[str, str]:
    env = {k: v for k, v in os.environ.items() if not k.startswith(("FREEMESH_", "PYTHONWARN"))}
    env |= {"HOME": str(work), "TMPDIR": str(work / "tmp"), "PYTHONDONTWRITEBYTECODE": "1"}
    env.pop("MPLCONFIGDIR", None)
    return env


def _address_space_limit() -> tuple[int, int]:
    soft, hard = resource.getrlimit(resource.RLIMIT_AS)
    cap = ADDRESS_SPACE_LIMIT if hard == resource.RLIM_INFINITY else min(hard, ADDRESS_SPACE_LIMIT)
    return cap, cap


_AS_LIMIT = _address_space_limit()


def _child_limits() -> None:
    """In the child before exec: the address-space safety net, no core files, and, for root,
    no capability to override file permissions (so that a read-only directory binds it as it
    binds any user)."""
    resource.setrlimit(resource.RLIMIT_AS, _AS_LIMIT)
    resource.setrlimit(resource.RLIMIT_CORE, (0, 0))
    if os.geteuid() == 0:
        for cap in (_CAP_DAC_OVERRIDE, _CAP_DAC_READ_SEARCH, _CAP_FOWNER):
            _LIBC.prctl(_PR_CAPBSET_DROP, cap, 0, 0, 0)


def _dac_binds_children() -> bool:
    """Whether a child started with :func:`_child_limits` is refused a read-only directory."""
    with tempfile.TemporaryDirectory() as d:
        ro = Path(d) / "ro"
        ro.mkdir(mode=0o555)
        ro.chmod(0o555)
        probe = [sys.executable, "-c", f"open({str(ro / 'x')!r}, 'w')"]
        with _SPAWN:
            proc = subprocess.run(probe, preexec_fn=_child_limits, capture_output=True)
        ro.chmod(0o755)
        return proc.returncode != 0


def spawn(
    argv: list[str], work: Path, logs: Path, stdout: Any = None, timeout: float = TIMEOUT_S
) -> tuple[subprocess.Popen, float]:
    """Start ``argv`` in ``work``; standard output and error go to files in ``logs`` unless
    ``stdout`` is given (e.g. ``subprocess.PIPE``)."""
    out = open(logs / "stdout", "wb") if stdout is None else None
    err = open(logs / "stderr", "wb")
    try:
        with _SPAWN:
            proc = subprocess.Popen(
                argv,
                cwd=work,
                env=child_env(work),
                stdin=subprocess.DEVNULL,
                stdout=out if stdout is None else stdout,
                stderr=err,
                preexec_fn=_child_limits,
                start_new_session=True,
            )
    finally:
        if out is not None:
            out.close()
        err.close()
    return proc, time.monotonic()


def reap(proc: subprocess.Popen, t0: float, logs: Path, timeout: float = TIMEOUT_S) -> Result:
    """Wait for the child (killing its process group after ``timeout``), with its peak RSS."""
    deadline = t0 + timeout
    timed_out = False
    while True:
        pid, status, usage = os.wait4(proc.pid, os.WNOHANG)
        if pid:
            break
        if time.monotonic() > deadline:
            timed_out = True
            with contextlib.suppress(ProcessLookupError):
                os.killpg(proc.pid, signal.SIGKILL)
            pid, status, usage = os.wait4(proc.pid, 0)
            break
        time.sleep(0.02)
    seconds = time.monotonic() - t0
    code = os.waitstatus_to_exitcode(status)
    proc.returncode = code
    lingering = False
    with contextlib.suppress(ProcessLookupError, PermissionError):
        os.killpg(proc.pid, 0)
        lingering = True
        os.killpg(proc.pid, signal.SIGKILL)
    return Result(
        code=code,
        stdout=_read(logs / "stdout"),
        stderr=_read(logs / "stderr"),
        seconds=seconds,
        max_rss_kib=usage.ru_maxrss,
        timed_out=timed_out,
        lingering=lingering,
    )


def _read(path: Path) -> str:
    """A log as text, without newline translation (a stray carriage return stays visible)."""
    return path.read_bytes().decode("utf-8", errors="replace") if path.exists() else ""


def cli_argv(case: hc.Case, logs: Path) -> list[str]:
    if case.signal_at_rename is None:
        return [sys.executable, "-m", "freemesh.cli", *case.argv]
    marker = str(logs / "signalled")
    return [sys.executable, "-c", _SIGNAL_HOOK, str(case.signal_at_rename), marker, *case.argv]


# ---------------------------------------------------------------------------------------------
# The directory before and after


def snapshot(root: Path) -> dict[str, tuple]:
    """Every entry under ``root`` (symbolic links not followed, FIFOs not opened): its kind and,
    for a file, its size and SHA-256."""
    out: dict[str, tuple] = {}

    def walk(d: Path) -> None:
        with os.scandir(d) as it:
            for e in it:
                rel = os.path.relpath(e.path, root)
                st_ = e.stat(follow_symlinks=False)
                if stat.S_ISLNK(st_.st_mode):
                    out[rel] = ("link", os.readlink(e.path))
                elif stat.S_ISDIR(st_.st_mode):
                    out[rel] = ("dir",)
                    if st_.st_mode & stat.S_IRUSR and st_.st_mode & stat.S_IXUSR:
                        walk(Path(e.path))
                elif stat.S_ISREG(st_.st_mode):
                    digest = hashlib.sha256(Path(e.path).read_bytes()).hexdigest()
                    out[rel] = ("file", st_.st_size, digest)
                else:
                    out[rel] = ("other", stat.S_IFMT(st_.st_mode))

    walk(root)
    return out


def _is_library_cache(rel: str) -> bool:
    return any(
        rel == c or rel.startswith(c + os.sep) or c.startswith(rel + os.sep) for c in LIBRARY_CACHES
    )


def _allowed_new(outputs: tuple[str, ...]) -> set[str]:
    allowed = set()
    for o in outputs:
        p = Path(os.path.normpath(o))
        allowed.add(str(p))
        allowed.update(str(q) for q in p.parents if str(q) != ".")
    return allowed


# ---------------------------------------------------------------------------------------------
# Running the selected cases, two at a time


@dataclass
class Run:
    case: hc.Case
    work: Path
    logs: Path
    before: dict[str, tuple] | None = None
    result: Result | None = None
    failure: BaseException | None = None  # from making the files or starting the child


def _prepare_and_run(run: Run) -> Run:
    try:
        (run.work / "tmp").mkdir(parents=True)
        run.logs.mkdir()
        run.case.make(run.work)
        run.before = snapshot(run.work)
        proc, t0 = spawn(cli_argv(run.case, run.logs), run.work, run.logs)
        run.result = reap(proc, t0, run.logs)
    except BaseException as exc:  # reported by the case's test
        run.failure = exc
    return run


@pytest.fixture(scope="session")
def hostile_runs(request: pytest.FixtureRequest, tmp_path_factory) -> dict[str, Run]:
    selected = []
    for item in request.session.items:
        callspec = getattr(item, "callspec", None)
        case = callspec.params.get("case") if callspec is not None else None
        if isinstance(case, hc.Case):
            selected.append(case)
    runs = {}
    for case in sorted(selected, key=lambda c: not c.heavy):  # the long ones first
        base = tmp_path_factory.mktemp(case.id[:60])
        runs[case.id] = Run(case, base / "work", base / "logs")
    with ThreadPoolExecutor(max_workers=JOBS) as pool:
        list(pool.map(_prepare_and_run, runs.values()))
    if os.environ.get("HOSTILE_TIMINGS"):  # where to write each case's wall time, for tuning
        times = {k: r.result.seconds for k, r in runs.items() if r.result is not None}
        Path(os.environ["HOSTILE_TIMINGS"]).write_text(json.dumps(times, indent=1))
    return runs


@pytest.fixture(scope="session")
def dac_binds_children() -> bool:
    return _dac_binds_children()


# ---------------------------------------------------------------------------------------------
# The contract


_CONTROL = {chr(c) for c in range(0x20) if c != 0x0A} | {chr(c) for c in range(0x7F, 0xA0)}
_CONTROL |= {"\u2028", "\u2029"}


def control_characters(text: str) -> list[str]:
    return sorted({repr(c) for c in text if c in _CONTROL})


def verify(run: Run) -> None:
    case, r, work = run.case, run.result, run.work
    assert r is not None and run.before is not None
    what = f"{case.id}: {r.describe()}"
    assert not r.timed_out, f"still running after {TIMEOUT_S:.0f} s (killed): {what}"
    assert r.max_rss_kib < MEMORY_CEILING_KIB, f"peak RSS over 2 GiB: {what}"
    assert not r.lingering, f"left processes running: {what}"
    assert "Traceback" not in r.stderr, f"traceback: {what}"
    assert "internal error" not in r.stderr, f"internal error: {what}"
    assert r.code in case.codes, f"expected exit {case.codes}: {what}"
    bad = control_characters(r.stderr)
    assert not bad, f"terminal control characters {bad} on stderr: {what}"
    if case.printable_stdout:
        bad = control_characters(r.stdout)
        assert not bad, f"terminal control characters {bad} on stdout: {what}"

    after = snapshot(work)
    changed = sorted(p for p, sig in run.before.items() if after.get(p) != sig)
    assert not changed, f"inputs changed or removed: {changed}: {what}"
    new = sorted(p for p in set(after) - set(run.before) if not _is_library_cache(p))
    lines = r.stderr.splitlines()

    if r.code == 2:
        assert not new, f"refused, but created {new}: {what}"
        assert len(lines) == 1 and lines[0].startswith("error: "), f"not one error line: {what}"
        assert r.stdout == "", f"refused, but printed to stdout: {what}"
        for word in case.error_has:
            assert word.lower() in lines[0].lower(), f"the error does not name {word!r}: {what}"
        for word in case.error_lacks:
            assert word.lower() not in lines[0].lower(), f"the error says {word!r}: {what}"
        return
    if r.code in (0, 1):
        stray = sorted(set(new) - _allowed_new(case.outputs))
        assert not stray, f"unexpected new files {stray}: {what}"
        missing = [o for o in case.outputs if not (work / o).exists()]
        assert not missing, f"expected outputs missing {missing}: {what}"
        prefixes = ("warning: ",) if r.code == 0 else ("warning: ", "error: ")
        noise = [ln for ln in lines if not ln.startswith(prefixes)]
        assert not noise, f"stderr lines that are not {prefixes}: {noise}: {what}"
        if case.check is not None:
            case.check(r, work)
        return
    # Ended by a signal, or by the command line's handling of one.
    assert not new, f"interrupted, but left {new}: {what}"
    assert len(lines) <= 1 and all(ln.startswith("error: ") for ln in lines), what
    if case.signal_at_rename is not None:
        assert (run.logs / "signalled").exists(), (
            f"the signal was never sent: no file was renamed into the directory: {what}"
        )


@pytest.mark.parametrize("case", CASES, ids=[c.id for c in CASES])
def test_hostile_input(case: hc.Case, hostile_runs: dict[str, Run], dac_binds_children: bool):
    if case.needs_dac and not dac_binds_children:
        pytest.skip("running as root without the means to drop CAP_DAC_OVERRIDE for the child")
    run = hostile_runs[case.id]
    if run.failure is not None:
        raise run.failure
    verify(run)


def test_the_catalogue_covers_every_input_kind():
    kinds: dict[str, int] = {}
    for c in CASES:
        kinds[c.kind] = kinds.get(c.kind, 0) + 1
    expected = {"json", "geojson", "wkt", "dxf", "cad", "geo", "npz", "meshfile", "cli", "signal"}
    assert set(kinds) == expected and len(CASES) >= 100, kinds


# ---------------------------------------------------------------------------------------------
# A closed standard output (``freemesh quality m.json | head -1``)


def _quality_with_pipe(tmp_path: Path, close_first: bool) -> tuple[Result, bytes]:
    work, logs = tmp_path / "work", tmp_path / "logs"
    (work / "tmp").mkdir(parents=True)
    logs.mkdir()
    hc.write_json(work / "m.json", hc.GOOD_MESH)
    before = snapshot(work)
    argv = [sys.executable, "-m", "freemesh.cli", "quality", "m.json"]
    proc, t0 = spawn(argv, work, logs, stdout=subprocess.PIPE)
    assert proc.stdout is not None
    first = b""
    if not close_first:
        first = proc.stdout.readline()  # like head -1: one line, then the pipe closes
    proc.stdout.close()
    result = reap(proc, t0, logs)
    assert snapshot(work) == before
    return result, first


def test_quality_piped_into_head_ends_quietly(tmp_path: Path):
    r, first = _quality_with_pipe(tmp_path, close_first=False)
    assert not r.timed_out and r.max_rss_kib < MEMORY_CEILING_KIB, r.describe()
    assert first.startswith(b"quads"), first
    assert r.code in (0, 141), r.describe()
    assert r.stderr == "", f"a closed pipe must end quietly: {r.describe()}"


def test_quality_into_a_pipe_closed_before_output_ends_quietly(tmp_path: Path):
    r, _ = _quality_with_pipe(tmp_path, close_first=True)
    assert not r.timed_out and r.max_rss_kib < MEMORY_CEILING_KIB, r.describe()
    assert "BrokenPipeError" not in r.stderr and "Exception ignored" not in r.stderr, r.describe()
    assert r.stderr == "", f"a closed pipe must end quietly: {r.describe()}"
    assert r.code in (1, 141, -signal.SIGPIPE), r.describe()


# ---------------------------------------------------------------------------------------------
# Property tests: valid files damaged at random, ``main`` called in forks of a warm server

PROPERTY = settings(
    max_examples=25,
    derandomize=True,
    database=None,  # the same 25 examples every run; nothing written into the repository
    deadline=None,
    suppress_health_check=[
        HealthCheck.function_scoped_fixture,
        HealthCheck.too_slow,
        HealthCheck.data_too_large,
    ],
)

HOSTILE_VALUES: list[Any] = [
    1e308,
    -1e308,
    1e-320,
    float("nan"),
    float("inf"),
    -float("inf"),
    10**400,
    0,
    -1,
    "1",
    "",
    None,
    True,
    [],
    {},
    [[]],
]
HOSTILE_DXF_VALUES = ["nan", "inf", "-inf", "1e308", "1e999", "-1e300", "1e-320", "", "x", "-0"]


class ForkServer:
    """:func:`hostile_cases.serve` in a child process: ``main(argv)`` run in a fork of it, so a
    call starts warm, yet a crash, a hang or a runaway allocation stays in that fork."""

    def __init__(self, base: Path) -> None:
        self.base = base
        (base / "tmp").mkdir(parents=True)
        tests = str(Path(__file__).resolve().parent)
        code = f"import sys; sys.path.insert(0, {tests!r}); import hostile_cases as h; h.serve()"
        with _SPAWN, open(base / "server.err", "wb") as err:
            self.proc = subprocess.Popen(
                [sys.executable, "-c", code],
                cwd=base,
                env=child_env(base),
                stdin=subprocess.PIPE,
                stdout=subprocess.PIPE,
                stderr=err,
                preexec_fn=_child_limits,
                start_new_session=True,
                text=True,
            )
        self.calls = 0

    def run(self, argv: list[str], cwd: Path, timeout: float = 30.0) -> Result:
        assert self.proc.stdin is not None and self.proc.stdout is not None
        self.calls += 1
        logs = self.base / f"call{self.calls}"
        logs.mkdir()
        request = {
            "argv": argv,
            "cwd": str(cwd),
            "out": str(logs / "stdout"),
            "err": str(logs / "stderr"),
            "timeout": timeout,
            "headroom": 3 * 1024**3,
        }
        self.proc.stdin.write(json.dumps(request) + "\n")
        self.proc.stdin.flush()
        line = self.proc.stdout.readline()
        assert line, f"the fork server died: {_read(self.base / 'server.err')[-2000:]}"
        a = json.loads(line)
        return Result(
            code=a["code"],
            stdout=_read(logs / "stdout"),
            stderr=_read(logs / "stderr"),
            seconds=a["seconds"],
            max_rss_kib=a["max_rss_kib"],
            timed_out=a["timed_out"],
            lingering=False,
        )

    def close(self) -> None:
        assert self.proc.stdin is not None
        self.proc.stdin.close()
        try:
            self.proc.wait(timeout=30)
        except subprocess.TimeoutExpired:
            os.killpg(self.proc.pid, signal.SIGKILL)
            self.proc.wait()


@pytest.fixture(scope="session")
def fork_server(tmp_path_factory) -> Iterator[ForkServer]:
    server = ForkServer(tmp_path_factory.mktemp("forkserver"))
    yield server
    server.close()


def run_damaged(
    server: ForkServer,
    tmp_path: Path,
    files: dict[str, bytes],
    argv: list[str],
    output: str | None = None,
) -> tuple[Result, Path]:
    """Write ``files`` into a fresh directory, run ``freemesh *argv`` there (through the fork
    server) and check the contract: exit 0 or 2, one error line when refused, only warnings
    when accepted, no traceback, no file but ``output`` (only on success), inputs unchanged."""
    d = Path(tempfile.mkdtemp(dir=tmp_path))
    for name, data in files.items():
        (d / name).write_bytes(data)
    before = snapshot(d)
    r = server.run(argv, d)
    what = r.describe()
    assert not r.timed_out, f"still running after 30 s: {what}"
    assert r.max_rss_kib < MEMORY_CEILING_KIB, f"peak RSS over 2 GiB: {what}"
    assert "Traceback" not in r.stderr and "internal error" not in r.stderr, what
    assert r.code in (0, 2), what
    after = snapshot(d)
    assert all(after.get(p) == sig for p, sig in before.items()), f"an input changed: {what}"
    new = sorted(set(after) - set(before))
    lines = r.stderr.splitlines()
    if r.code == 2:
        assert len(lines) == 1 and lines[0].startswith("error: "), f"not one error line: {what}"
        assert not new, f"refused, but created {new}: {what}"
    else:
        assert all(ln.startswith("warning: ") for ln in lines), f"not only warnings: {what}"
        assert new == ([output] if output else []), f"new files {new}: {what}"
    return r, d


def byte_damage(data: bytes) -> st.SearchStrategy[bytes]:
    n = len(data)
    truncate = st.integers(0, n - 1).map(lambda k: data[:k])
    flip = st.tuples(st.integers(0, n - 1), st.integers(1, 255)).map(
        lambda t: data[: t[0]] + bytes([data[t[0]] ^ t[1]]) + data[t[0] + 1 :]
    )
    insert = st.tuples(st.integers(0, n), st.binary(min_size=1, max_size=64)).map(
        lambda t: data[: t[0]] + t[1] + data[t[0] :]
    )
    return st.one_of(truncate, flip, insert)


def _paths(obj: Any, prefix: tuple = ()) -> list[tuple]:
    """Every path into a JSON value (keys and indices)."""
    out = [prefix]
    if isinstance(obj, dict):
        for k, v in obj.items():
            out += _paths(v, (*prefix, k))
    elif isinstance(obj, list):
        for i, v in enumerate(obj):
            out += _paths(v, (*prefix, i))
    return out


def _edited(obj: Any, path: tuple, value: Any, drop: bool) -> Any:
    if not path:
        return value
    head, rest = path[0], path[1:]
    if isinstance(obj, dict):
        out = dict(obj)
        if drop and not rest:
            del out[head]
        else:
            out[head] = _edited(obj[head], rest, value, drop)
        return out
    out = list(obj)
    if drop and not rest:
        del out[head]
    else:
        out[head] = _edited(obj[head], rest, value, drop)
    return out


def json_damage(obj: Any) -> st.SearchStrategy[bytes]:
    """A JSON document damaged: a key or item dropped, a value replaced by a hostile one (huge,
    NaN, a string, ...), or its text truncated, flipped or garbled."""
    paths = _paths(obj)
    structural = st.tuples(
        st.sampled_from(paths), st.sampled_from(HOSTILE_VALUES), st.booleans()
    ).map(
        lambda t: json.dumps(_edited(obj, t[0], t[1], drop=t[2] and bool(t[0]))).encode()
    )  # fmt: skip
    return st.one_of(structural, byte_damage(json.dumps(obj).encode()))


DOMAIN_OBJECT = {
    "name": "plate",
    "outer": hc.rect_points(6, 4),
    "holes": [[[2, 1], [2, 2], [3, 2], [3, 1]]],
}
GEOJSON = {
    "type": "FeatureCollection",
    "features": [
        hc.feature([hc.rect_points(2, 2), [[0.5, 0.5], [0.5, 1.5], [1.5, 1.5], [1.5, 0.5]]], "a"),
        hc.feature([[[2, 0], [4, 0], [4, 2], [2, 2]]], "b"),
    ],
}


@PROPERTY
@given(data=st.one_of(json_damage(DOMAIN_OBJECT), json_damage(hc.rect_points(4, 3))))
def test_damaged_domain_json_is_checked_or_refused(data: bytes, tmp_path: Path, fork_server):
    run_damaged(fork_server, tmp_path, {"d.json": data}, ["check", "d.json"])


@PROPERTY
@given(data=json_damage(GEOJSON))
def test_damaged_geojson_is_checked_or_refused(data: bytes, tmp_path: Path, fork_server):
    run_damaged(fork_server, tmp_path, {"g.geojson": data}, ["check", "g.geojson"])


_DXF = hc.dxf_bytes()


def dxf_damage() -> st.SearchStrategy[bytes]:
    lines = _DXF.decode().splitlines()
    numeric = []
    for k in range(1, len(lines), 2):  # group code, value, group code, value, ...
        with contextlib.suppress(ValueError):
            float(lines[k])
            numeric.append(k)
    numbers = st.tuples(st.sampled_from(numeric), st.sampled_from(HOSTILE_DXF_VALUES)).map(
        lambda t: "\n".join([*lines[: t[0]], t[1], *lines[t[0] + 1 :]]).encode()
    )
    return st.one_of(numbers, byte_damage(_DXF))


@PROPERTY
@given(data=dxf_damage())
def test_damaged_dxf_is_checked_or_refused(data: bytes, tmp_path: Path, fork_server):
    run_damaged(fork_server, tmp_path, {"p.dxf": data}, ["check", "p.dxf", "--size", "1"])


def _policy_bytes(arrays: dict[str, np.ndarray]) -> bytes:
    import io

    buf = io.BytesIO()
    np.savez(buf, **arrays)
    return buf.getvalue()


_POLICY = hc.policy_arrays()
_POLICY_NAMES = sorted(_POLICY)


def npz_damage() -> st.SearchStrategy[bytes]:
    """A policy file damaged as bytes, by one of the catalogue's array damages, or by one
    value of one array replaced by a hostile number."""

    def poke(t: tuple[str, float, int]) -> bytes:
        name, value, at = t
        a = _POLICY[name].copy()
        a.flat[at % a.size] = value
        return _policy_bytes(_POLICY | {name: a})

    values = st.sampled_from([float("nan"), float("inf"), -float("inf"), 3e38, -3e38, 0.0])
    pokes = st.tuples(
        st.sampled_from([n for n in _POLICY_NAMES if n != "header"]), values, st.integers(0, 10**6)
    ).map(poke)
    named = st.sampled_from(sorted(hc.POLICY_DAMAGES)).map(
        lambda k: _policy_bytes(hc.POLICY_DAMAGES[k](dict(_POLICY)))
    )
    return st.one_of(byte_damage(_policy_bytes(_POLICY)), named, pokes)


@PROPERTY
@given(data=npz_damage())
def test_damaged_policy_meshes_or_is_refused(data: bytes, tmp_path: Path, fork_server):
    files = {"p.npz": data, "d.json": json.dumps(hc.POLICY_DOMAIN).encode()}
    argv = ["mesh", "d.json", "-o", "m.json", "--model", "p.npz"]
    r, d = run_damaged(fork_server, tmp_path, files, argv, output="m.json")
    if r.code == 0:
        hc.mesh_output("m.json")(r, d)


@PROPERTY
@given(data=json_damage(hc.GOOD_MESH))
def test_damaged_mesh_json_gives_json_quality_or_is_refused(
    data: bytes, tmp_path: Path, fork_server
):
    r, d = run_damaged(fork_server, tmp_path, {"m.json": data}, ["quality", "m.json", "--json"])
    if r.code == 0:
        hc.quality_json(r, d)
