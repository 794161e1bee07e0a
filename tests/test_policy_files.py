"""Policy files are input: checked whole before use, every damage one PolicyError line."""

from __future__ import annotations

import io
import itertools
import json
import zipfile
from pathlib import Path

import numpy as np
import pytest

from freemesh.errors import InputError, PolicyError
from freemesh.extraction.policy import MLPPolicy, shipped_policy_path
from freemesh.io import policy_files


def shipped_arrays() -> dict[str, np.ndarray]:
    with np.load(shipped_policy_path()) as z:
        return {k: z[k] for k in z.files}


def header(data) -> np.ndarray:
    return np.frombuffer(json.dumps(data).encode(), dtype=np.uint8)


def damaged(tmp_path: Path, **changes) -> Path:
    """The shipped policy with arrays replaced (None: removed), as a new file."""
    arrays = shipped_arrays()
    for k, v in changes.items():
        if v is None:
            arrays.pop(k)
        else:
            arrays[k] = v
    p = tmp_path / "policy.npz"
    np.savez(p, **arrays)
    return p


W = shipped_arrays()

DAMAGE = {
    "nan weights": ({"w2": np.full_like(W["w2"], np.nan)}, "array 'w2' has a non-finite"),
    "inf bias": ({"b5": np.full_like(W["b5"], np.inf)}, "array 'b5' has a non-finite"),
    "nan mean": ({"mean": np.full(16, np.nan, np.float32)}, "array 'mean' has a non-finite"),
    "huge weights": ({"w0": np.full(W["w0"].shape, 1e300)}, "'w0' has a value beyond float32"),
    "huge mean": ({"mean": np.full(16, -1e39)}, "'mean' has a value beyond float32"),
    "wrong shape": ({"w3": W["w3"][:5]}, "w3 have shape (5, 32), not (64, m)"),
    "bias shape": ({"b1": W["b1"][:7]}, "bias b1 has shape (7,), not (128,)"),
    "1d weights": ({"w0": W["w0"].ravel()}, "w0 have shape (1024,)"),
    "zero std": ({"std": np.zeros(16, np.float32)}, "'std' must be positive"),
    "negative std": ({"std": -np.ones(16, np.float32)}, "'std' must be positive"),
    "std shape": ({"std": np.ones(15, np.float32)}, "'std' has shape (15,)"),
    "complex": ({"w0": W["w0"].astype(np.complex64)}, "must be real floating point"),
    "integer": ({"w0": W["w0"].astype(np.int32)}, "must be real floating point"),
    "long double": ({"w0": W["w0"].astype(np.longdouble)}, "must be real floating point"),
    "no header": ({"header": None}, "no array 'header'"),
    "no std": ({"std": None}, "no array 'std'"),
    "gap in layers": ({"w9": W["w0"], "b9": W["b0"]}, "without gaps"),
    "unknown array": ({"extra": W["b0"]}, "unexpected array"),
    "99 rules": ({"header": header({"head": "classify", "n_rules": 99})}, "names 99 rules"),
    "0 rules": ({"header": header({"head": "classify", "n_rules": 0})}, "names 0 rules"),
    "rules not an int": ({"header": header({"head": "classify", "n_rules": 4.0})}, "whole"),
    "rules a bool": ({"header": header({"head": "classify", "n_rules": True})}, "whole"),
    "outputs for 3 rules": (
        {"header": header({"head": "classify", "n_rules": 3})},
        "needs 5",
    ),
    "unknown head": ({"header": header({"head": "vote", "n_rules": 4})}, "unknown output head"),
    "header a list": ({"header": header([1, 2])}, "not a JSON object"),
    "header not utf-8": ({"header": np.array([255, 254], np.uint8)}, "not a JSON object"),
    "header floats": ({"header": np.zeros(4)}, "'header' must be bytes"),
    "meta a list": ({"header": header({"head": "classify", "n_rules": 4, "meta": []})}, "meta"),
}


@pytest.mark.parametrize("case", sorted(DAMAGE))
def test_damaged_policy_is_refused(tmp_path: Path, case: str) -> None:
    changes, words = DAMAGE[case]
    p = damaged(tmp_path, **changes)
    with pytest.raises(PolicyError, match="not a usable FreeMesh policy file") as info:
        MLPPolicy.load(p)
    message = str(info.value)
    assert words in message and "\n" not in message
    assert isinstance(info.value, InputError)


def test_the_shipped_policy_passes_the_checks() -> None:
    policy = MLPPolicy.load(shipped_policy_path())
    assert policy.n_rules == 4 and len(policy.weights) == 6


def test_a_regress_head_policy_passes(tmp_path: Path) -> None:
    arrays = shipped_arrays()
    arrays["w5"], arrays["b5"] = arrays["w5"][:, :3], arrays["b5"][:3]
    arrays["header"] = header({"head": "regress", "n_rules": 3})
    p = tmp_path / "regress.npz"
    np.savez(p, **arrays)
    assert MLPPolicy.load(p).head == "regress"


@pytest.mark.parametrize(
    "content, words",
    [
        (b"", "not an .npz archive"),
        (bytes(range(256)) * 4, "not an .npz archive"),
        (b"PK\x03\x04" + b"\0" * 60, "not an .npz archive"),
    ],
)
def test_garbage_is_refused_without_pickle_advice(tmp_path: Path, content, words) -> None:
    p = tmp_path / "bad.npz"
    p.write_bytes(content)
    with pytest.raises(PolicyError, match=words) as info:
        MLPPolicy.load(p)
    assert "pickle" not in str(info.value)


def test_a_pickled_array_is_refused_and_not_run(tmp_path: Path) -> None:
    p = tmp_path / "pickle.npz"
    np.savez(p, **{**shipped_arrays(), "w0": np.array([object()], dtype=object)})
    with pytest.raises(PolicyError, match="must be real floating point"):
        MLPPolicy.load(p)


def test_a_huge_declared_array_is_refused_before_reading(tmp_path: Path) -> None:
    """A member whose .npy header declares 10^10 floats (a zip bomb in spirit) is refused from
    the header alone: nothing is decompressed."""
    buf = io.BytesIO()
    np.lib.format.write_array_header_1_0(
        buf, {"descr": "<f4", "fortran_order": False, "shape": (100_000, 100_000)}
    )
    p = tmp_path / "bomb.npz"
    with zipfile.ZipFile(p, "w") as z:
        for k, v in shipped_arrays().items():
            if k != "w1":
                with z.open(f"{k}.npy", "w") as f:
                    np.lib.format.write_array(f, v)
        z.writestr("w1.npy", buf.getvalue())
    with pytest.raises(PolicyError, match="parameters; at most"):
        MLPPolicy.load(p)


def test_missing_and_directory(tmp_path: Path) -> None:
    with pytest.raises(PolicyError, match="does not exist"):
        MLPPolicy.load(tmp_path / "none.npz")
    with pytest.raises(PolicyError, match="is not a file"):
        MLPPolicy.load(tmp_path)


def test_limits_are_generous_for_real_networks() -> None:
    """The paper's largest architecture (Table 8) is far inside the limits."""
    sizes = [16, 32, 64, 128, 64, 32, 16, 6]
    params = sum(a * b + b for a, b in itertools.pairwise(sizes))
    assert params < policy_files.MAX_PARAMETERS / 100
    assert len(sizes) - 1 < policy_files.MAX_LAYERS
