"""The policy file: a trained network's layers and input scaling in one ``.npz``.

Arrays ``w0, b0, w1, b1, ...`` (float32; ``w_k`` of shape ``(inputs, outputs)``, so a layer is
``h @ w_k + b_k``), ``mean`` and ``std`` (the input standardisation) and ``header``, a JSON
object as bytes: ``head`` ("classify" or "regress"), ``n_rules`` and ``meta`` (how it was
trained). The arrays are read back as float64. Meshing reads these files without torch.

A policy file is input like any other (``--model``), so :func:`read_policy_file` checks it
whole before anything uses it: the archive's members and their sizes from the ``.npy`` headers
before a byte is decompressed (a small file may inflate to gigabytes), every array real
floating point, finite and within float32's range (the format's own numbers: a larger one
written back becomes infinite, and the forward pass overflows to NaN outputs that the mesher
would step past without a word), the layers' shapes a chain from the state's 16 numbers to the
head's outputs, ``std`` positive, the header's fields and ranges. The compiled forward pass then
never reads past what was checked. Anything else is one :class:`~freemesh.errors.PolicyError`
line.
"""

from __future__ import annotations

import json
import re
import zipfile
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from freemesh.errors import PolicyError, one_line, printable
from freemesh.io.files import write_npz

#: Most parameters a policy may have (the shipped one has about 25,000): a bound on memory.
MAX_PARAMETERS = 10_000_000
#: Most hidden layers.
MAX_LAYERS = 64
#: Largest magnitude of a number (the file's numbers are float32).
FLOAT32_MAX = float(np.finfo(np.float32).max)
#: Largest header, in bytes.
MAX_HEADER_BYTES = 1_000_000

_LAYER = re.compile(r"^([wb])(\d{1,3})$")


def write_policy_file(
    path: str | Path,
    weights: tuple[np.ndarray, ...],
    biases: tuple[np.ndarray, ...],
    mean: np.ndarray,
    std: np.ndarray,
    header: dict[str, Any],
) -> None:
    arrays = {f"w{k}": np.asarray(w, np.float32) for k, w in enumerate(weights)}
    arrays |= {f"b{k}": np.asarray(b, np.float32) for k, b in enumerate(biases)}
    arrays["mean"] = np.asarray(mean, np.float32)
    arrays["std"] = np.asarray(std, np.float32)
    arrays["header"] = np.frombuffer(json.dumps(header).encode(), dtype=np.uint8)
    write_npz(arrays, path)


def read_policy_file(
    path: str | Path,
    n_inputs: int = 16,
    heads: tuple[str, ...] = ("classify", "regress"),
    max_rules: int = 4,
    n_outputs: Callable[[str, int], int] | None = None,
) -> dict[str, Any]:
    """``{"weights", "biases", "mean", "std", "header"}`` of a policy file checked whole
    (module docstring); :class:`PolicyError` naming the problem otherwise.

    ``heads`` are the output heads known, ``max_rules`` the most rules a head may rank and
    ``n_outputs(head, n_rules)`` the width of the last layer (unchecked when None).
    """
    p = Path(path)
    shown = printable(str(p))
    if not p.exists():
        raise PolicyError(f"policy file '{shown}' does not exist")
    if not p.is_file():
        raise PolicyError(f"policy file '{shown}' is not a file")

    def bad(why: str) -> PolicyError:
        return PolicyError(f"'{shown}' is not a usable FreeMesh policy file: {why}")

    shapes = _member_shapes(p, bad)
    arrays = _load_arrays(p, shapes, bad)
    header = _header(arrays.pop("header"), bad)
    head, n_rules = header["head"], header["n_rules"]
    if head not in heads:
        raise bad(f"unknown output head {printable(repr(head))} (known: {', '.join(heads)})")
    if not 1 <= n_rules <= max_rules:
        raise bad(f"its header names {n_rules} rules; a policy ranks 1 to {max_rules}")
    n = len(shapes) // 2 - 1  # w_k and b_k pairs besides mean and std
    weights = tuple(arrays[f"w{k}"] for k in range(n))
    biases = tuple(arrays[f"b{k}"] for k in range(n))
    width = n_inputs
    for k, (w, b) in enumerate(zip(weights, biases, strict=True)):
        if w.ndim != 2 or w.shape[0] != width:
            raise bad(f"layer {k}'s weights w{k} have shape {w.shape}, not ({width}, m)")
        if b.shape != (w.shape[1],):
            raise bad(f"layer {k}'s bias b{k} has shape {b.shape}, not ({w.shape[1]},)")
        width = w.shape[1]
    if n_outputs is not None and width != n_outputs(head, n_rules):
        raise bad(
            f"its last layer has {width} outputs; the '{head}' head with {n_rules} rules "
            f"needs {n_outputs(head, n_rules)}"
        )
    mean, std = arrays["mean"], arrays["std"]
    for name, a in (("mean", mean), ("std", std)):
        if a.shape != (n_inputs,):
            raise bad(f"'{name}' has shape {a.shape}, not ({n_inputs},)")
    if not (std > 0.0).all():
        raise bad(f"'std' must be positive, but entry {int(np.argmax(~(std > 0.0)))} is not")
    return {"weights": weights, "biases": biases, "mean": mean, "std": std, "header": header}


def _member_shapes(p: Path, bad: Callable[[str], PolicyError]) -> dict[str, tuple[int, ...]]:
    """The arrays' names and shapes from the ``.npy`` headers, before any data is read."""
    try:
        archive = zipfile.ZipFile(p)
    except (zipfile.BadZipFile, OSError, ValueError) as exc:
        raise bad(f"not an .npz archive ({one_line(exc)})") from None
    shapes: dict[str, tuple[int, ...]] = {}
    with archive:
        members = archive.infolist()
        if len(members) > 2 * MAX_LAYERS + 3:
            raise bad(f"it holds {len(members)} arrays")
        for info in members:
            name = info.filename.removesuffix(".npy")
            if not (name in ("mean", "std", "header") or _LAYER.match(name)):
                raise bad(f"unexpected array {printable(repr(info.filename))}")
            try:
                with archive.open(info) as f:
                    version = np.lib.format.read_magic(f)
                    read = {(1, 0): np.lib.format.read_array_header_1_0}.get(
                        version, np.lib.format.read_array_header_2_0
                    )
                    shape, _, dtype = read(f)
            except Exception as exc:  # a damaged member: zlib, npy magic, header syntax
                raise bad(f"array '{name}' cannot be read ({one_line(exc)})") from None
            want = np.dtype(np.uint8) if name == "header" else None
            if want is not None and dtype != want:
                raise bad(f"'header' must be bytes (uint8), not {dtype}")
            if want is None and not (np.issubdtype(dtype, np.floating) and dtype.itemsize <= 8):
                raise bad(f"array '{name}' must be real floating point, not {dtype}")
            shapes[name] = tuple(int(d) for d in shape)
    missing = [k for k in ("header", "mean", "std", "w0", "b0") if k not in shapes]
    if missing:
        raise bad(f"it has no array '{missing[0]}'")
    layers = sorted(int(_LAYER.match(k).group(2)) for k in shapes if k.startswith("w"))
    biases = sorted(int(_LAYER.match(k).group(2)) for k in shapes if k.startswith("b"))
    if layers != list(range(len(layers))) or biases != layers or len(layers) > MAX_LAYERS:
        raise bad("its layers are not w0, b0, w1, b1, ... without gaps")
    sizes = {k: int(np.prod(s, dtype=np.float64)) for k, s in shapes.items()}
    if sizes["header"] > MAX_HEADER_BYTES:
        raise bad(f"its header has {sizes['header']:,} bytes")
    total = sum(v for k, v in sizes.items() if k != "header")
    if total > MAX_PARAMETERS:
        raise bad(f"it has {total:,} parameters; at most {MAX_PARAMETERS:,} are accepted")
    return shapes


def _load_arrays(
    p: Path, shapes: dict[str, tuple[int, ...]], bad: Callable[[str], PolicyError]
) -> dict[str, np.ndarray]:
    """Every array, the numbers as float64, each checked finite and within float32's range."""
    out: dict[str, np.ndarray] = {}
    try:
        with np.load(p, allow_pickle=False) as z:
            for name in shapes:
                a = z[name]
                out[name] = a if name == "header" else a.astype(np.float64)
    except Exception as exc:  # a member whose data is damaged behind a sound header
        raise bad(f"its arrays cannot be read ({one_line(exc)})") from None
    for name, a in out.items():
        if name != "header" and not np.isfinite(a).all():
            raise bad(f"array '{name}' has a non-finite value (NaN or infinity)")
        if name != "header" and a.size and float(np.abs(a).max()) > FLOAT32_MAX:
            raise bad(
                f"array '{name}' has a value beyond float32's range ({float(np.abs(a).max()):.3g})"
            )
    return out


def _header(raw: np.ndarray, bad: Callable[[str], PolicyError]) -> dict[str, Any]:
    try:
        header = json.loads(bytes(raw.ravel()).decode("utf-8"))
    except (UnicodeDecodeError, ValueError, RecursionError):
        raise bad("its header is not a JSON object") from None
    if not isinstance(header, dict):
        raise bad("its header is not a JSON object")
    for key in ("head", "n_rules"):
        if key not in header:
            raise bad(f"its header has no '{key}'")
    n_rules = header["n_rules"]
    if isinstance(n_rules, bool) or not isinstance(n_rules, int):
        raise bad(f"its header's n_rules must be a whole number, not {printable(repr(n_rules))}")
    if not isinstance(header.get("meta", {}), dict):
        raise bad("its header's meta must be a JSON object")
    return header
