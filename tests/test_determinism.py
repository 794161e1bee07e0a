"""The learning stages give the same bytes on every x86-64 CPU and with any thread count.

A tiny A2C run (the pipeline's settings: rule head, automatic closure), one with the paper
profile's (a learnt log sigma, rules 0-2, patience, the last four-loop closed) and a tiny FNN
training run in fresh processes that vary what could change a float: the machine code numba
compiles (``NUMBA_CPU_NAME=generic``, plain SSE2, with glibc's libm told that the CPU has
neither AVX2 nor FMA, against this CPU's own code: AVX2 and FMA here), torch's CPU kernels
(``ATEN_CPU_CAPABILITY`` default, avx2, and avx512 where the CPU has it) and the thread count
(1 or 2, numba's and torch's). Their files (:data:`OUTPUTS`) must be equal byte for byte.
These settings are read once, when numba compiles and when torch loads, hence the
subprocesses; each numba target compiles into a cache folder of its own in the test's
temporary folder (neither the user's cache nor another target's code is read). With torch
doing the arithmetic (before :mod:`freemesh.learn.dense`) the capability alone changed every
episode's return from the first one, and the element counts from episode 23 on.
"""

from __future__ import annotations

import hashlib
import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

TESTS = Path(__file__).resolve().parent
PENTAGON = TESTS.parent / "domains" / "pentagon.json"
DENSE = TESTS.parent / "src" / "freemesh" / "learn" / "dense.py"

CHILD = """
import sys
from pathlib import Path

out, threads = Path(sys.argv[1]), int(sys.argv[2])
sys.path.insert(0, sys.argv[3])
import llvmlite.binding as llvm
import numba
import torch
from test_experience import grid_mesh

from freemesh.io.episodes import write_meshes
from freemesh.learn import a2c
from freemesh.learn.experience import ExtractionConfig, extract_samples
from freemesh.learn.fnn import FNNConfig, train_fnn

torch.set_num_threads(threads)
cfg = a2c.A2CConfig(episodes=4, max_steps=60)
model, records = a2c.train(sys.argv[4], cfg)
a2c.save(model, out / "model.pt", cfg)
write_meshes(records, out / "episodes.npz")
# the paper profile's A2C: a learnt log sigma, rules 0-2, patience, the last four-loop closed
paper = a2c.A2CConfig(
    episodes=3, max_steps=80, patience=30, rules=(0, 1, 2), learn_std=True, closure="last",
    completion_reward=10.0,
)
model, records = a2c.train(sys.argv[4], paper)
a2c.save(model, out / "model_paper.pt", paper)
write_meshes(records, out / "episodes_paper.npz")
samples = extract_samples(*grid_mesh(4, 4), ExtractionConfig(min_elements=5, second_ring_draws=1))
fnn = FNNConfig(hidden=(16, 8), max_epochs=4, batch_size=64, threads=threads)
train_fnn(samples, fnn)[0].save(out / "policy.npz")
target = numba.config.CPU_NAME or llvm.get_host_cpu_name()
features = "" if numba.config.CPU_NAME else llvm.get_host_cpu_features().flatten()
print(torch.backends.cpu.get_cpu_capability(), target, numba.get_num_threads(), features)
"""

OUTPUTS = ("episodes.npz", "model.pt", "episodes_paper.npz", "model_paper.pt", "policy.npz")


def _cpu_flags() -> set[str]:
    try:
        return set(Path("/proc/cpuinfo").read_text().split())
    except OSError:
        return set()


def _capabilities() -> list[str]:
    """``default`` and the vector kernels this CPU can run (Linux's flags; default alone
    elsewhere)."""
    flags = _cpu_flags()
    return ["default"] + [c for c, f in (("avx2", "avx2"), ("avx512", "avx512f")) if f in flags]


def _run(tmp: Path, capability: str, cpu: str, threads: int) -> dict[str, bytes]:
    out = tmp / f"{capability}-{cpu}-{threads}"
    out.mkdir()
    env = dict(os.environ, ATEN_CPU_CAPABILITY=capability)
    env["NUMBA_CACHE_DIR"] = str(tmp / f"numba-{cpu}")  # one per target, nobody else's
    env.pop("NUMBA_CPU_FEATURES", None)
    env.pop("NUMBA_DISABLE_JIT", None)
    if cpu == "host":
        env.pop("NUMBA_CPU_NAME", None)
    else:
        env["NUMBA_CPU_NAME"] = cpu
        # and glibc's libm as on a CPU without AVX2 and FMA (exp, log, atan2... have variants
        # of their own there; both spellings, glibc before and after 2.33, unknown ones ignored)
        env["GLIBC_TUNABLES"] = "glibc.cpu.hwcaps=-AVX2_Usable,-FMA_Usable,-AVX2,-FMA"
    for var in ("OMP_NUM_THREADS", "MKL_NUM_THREADS", "NUMBA_NUM_THREADS"):
        env[var] = str(threads)
    args = [sys.executable, "-c", CHILD, str(out), str(threads), str(TESTS), str(PENTAGON)]
    done = subprocess.run(args, env=env, capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr[-3000:]
    # the settings asked for are the ones the child ran with, or the comparison proves nothing
    ran_capability, target, ran_threads, *features = done.stdout.splitlines()[-1].split()
    assert ran_capability == capability.upper()
    assert int(ran_threads) == threads
    if cpu == "host":
        # this CPU's code: its vector extensions, if it has them
        assert target not in ("generic", "")
        for flag in ("avx2", "fma"):
            if flag in _cpu_flags():
                assert f"+{flag}" in features[0].split(","), (flag, features)
    else:
        assert target == cpu
    return {name: (out / name).read_bytes() for name in OUTPUTS}


def _runs() -> list[tuple[str, str, int]]:
    """``(ATEN capability, numba target, threads)`` per process: the first this CPU's numba code
    with torch's default kernels on one thread; the others each change one axis, or two where
    that saves a compilation (numba's target changes only with its own cache folder, a cold
    compile of half a minute)."""
    caps = _capabilities()
    runs = [("default", "host", 1), (caps[-1], "host", 2), ("default", "generic", 2)]
    if len(caps) > 2:  # avx2 and avx512: the middle one too
        runs.append((caps[1], "host", 1))
    return runs


@pytest.mark.slow
def test_learning_outputs_are_the_same_bytes_on_every_cpu_target_and_thread_count(tmp_path):
    first, *others = [(run, _run(tmp_path, *run)) for run in _runs()]
    for setting, files in others:
        for name in OUTPUTS:
            assert files[name] == first[1][name], f"{name}: {setting} differs from {first[0]}"


def test_dense_kernels_are_cached_by_their_own_file():
    """The kernels of freemesh.learn.dense call no other file's compiled code (the module imports
    nothing of the package), so numba's own cache, stamped by dense.py alone, is right for them,
    and the meshing kernels' stamp (KERNEL_FILES) leaves them out."""
    from numba.core.caching import FunctionCache

    from freemesh.geom.compiled import KERNEL_FILES
    from freemesh.learn import dense

    text = DENSE.read_text()
    assert not re.search(r"^\s*(from|import)\s+freemesh\b", text, re.MULTILINE)
    assert "learn/dense.py" not in KERNEL_FILES
    stamp = hashlib.sha256(DENSE.read_bytes()).digest()  # numba's: the file's sha256
    for fn in (dense.affine, dense.input_grad, dense.weight_grad, dense.log_softmax):
        if hasattr(fn, "_cache"):  # not under NUMBA_DISABLE_JIT
            assert type(fn._cache) is FunctionCache, fn  # numba's own, not compiled.kernel's
            assert fn._cache._cache_file._source_stamp == stamp, fn


def test_dense_exp_and_log_are_libms_within_two_ulps():
    """freemesh.learn.dense's own exp and log (IEEE operations only, the same on every CPU) agree
    with libm's to two units in the last place, over the ranges the networks meet and beyond."""
    import math

    import numpy as np

    from freemesh.learn import dense

    rng = np.random.default_rng(0)
    xs = np.concatenate([rng.uniform(-40, 0, 3000), rng.uniform(-700, 700, 3000), [0.0, 1.0]])
    for x in xs:
        assert abs(dense.exp(x) - math.exp(x)) <= 2 * math.ulp(math.exp(x)), x
    ys = np.concatenate([rng.uniform(0.5, 5, 3000), np.exp(rng.uniform(-700, 700, 3000))])
    for y in [*ys, 1.0, 2.0, 1e-300]:
        assert abs(dense.log(y) - math.log(y)) <= 2 * math.ulp(math.log(y)), y
    assert dense.exp(0.0) == 1.0 and dense.log(1.0) == 0.0
    assert dense.exp(-800.0) == 0.0 and dense.exp(800.0) == math.inf
    assert dense.log(0.0) == -math.inf and math.isnan(dense.log(-1.0))
