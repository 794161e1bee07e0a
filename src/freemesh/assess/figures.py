"""The paper's training figures drawn from the pipeline's data files, as PNGs, offline.

* **Fig. 25** (:func:`fig25`), from ``data/a2c/curve.csv``: the elements per A2C episode whose
  quality is above 0, 0.3, 0.5 and 0.7, each level in a colour of its own, as the running mean
  over ``window`` episodes the paper plots, over the raw counts drawn faintly.
* **Table 6** (:func:`table6`), from ``data/eval/rounds.csv`` (or, before ``evaluate`` ran,
  each round's ``data/evolve/r*/summary.json``): per self-evolution round, the elements meshed,
  the valid ones and the samples gained.

``freemesh plots`` writes them (:func:`write_figures`). They are drawn on matplotlib's Agg
canvas without pyplot, like :mod:`freemesh.assess.plot`: no display, no global figure state,
and no network (the HTML of ``dvc plots show`` loads Vega from a CDN).
"""

from __future__ import annotations

import json
from pathlib import Path

import pandas as pd
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from freemesh.errors import InputError
from freemesh.io.files import atomic_write

#: Fig. 25's four lines: the column of ``curve.csv``, its label and its colour.
LEVELS = (
    ("elements_q0", "quality > 0", "tab:blue"),
    ("elements_q03", "quality > 0.3", "tab:orange"),
    ("elements_q05", "quality > 0.5", "tab:green"),
    ("elements_q07", "quality > 0.7", "tab:red"),
)
#: The mean lines' dashes, in the order of LEVELS: where two levels count the same elements
#: (often 0 and 0.3) the later line lies on the earlier, which still shows between its dashes.
DASHES = ("-", "--", "-.", ":")
#: Table 6's counts: the column of ``rounds.csv``, its label and its colour.
COUNTS = (
    ("total_elements", "elements meshed", "tab:blue"),
    ("valid_elements", "valid elements", "tab:green"),
    ("samples", "samples", "tab:purple"),
)
#: The files :func:`write_figures` writes, and what each is drawn from (under the data folder).
FILES = {
    "fig25_a2c_elements.png": "a2c/curve.csv",
    "table6_rounds.png": "eval/rounds.csv (or evolve/r*/summary.json)",
}


def fig25(curve: pd.DataFrame, window: int = 100) -> Figure:
    """Elements per A2C episode above the four quality levels: running means over ``window``
    episodes (fewer at the start), the per-episode counts faint behind them."""
    _require(curve, [c for c, _, _ in LEVELS], "a2c/curve.csv")
    x = curve["episode"] if "episode" in curve else pd.Series(range(len(curve)))
    w = max(1, min(window, len(curve)))
    fig = _canvas((8.0, 4.8))
    ax = fig.add_subplot()
    for (column, label, colour), dash in zip(LEVELS, DASHES, strict=True):
        counts = curve[column].astype(float)
        ax.plot(x, counts, color=colour, alpha=0.18, linewidth=0.6)
        mean = counts.rolling(w, min_periods=1).mean()
        ax.plot(x, mean, color=colour, linestyle=dash, linewidth=2.0, label=label)
    ax.set_xlabel("A2C episode")
    ax.set_ylabel("elements per episode")
    ax.set_title(f"Fig. 25: elements per A2C episode (running mean over {w} episodes)")
    ax.set_ylim(bottom=0)
    ax.grid(True, alpha=0.3)
    ax.legend(title="elements with", loc="upper left")
    fig.tight_layout()
    return fig


def table6(rounds: pd.DataFrame) -> Figure:
    """Per self-evolution round: elements meshed and valid elements (left), samples (right)."""
    _require(rounds, ["round", *(c for c, _, _ in COUNTS)], "eval/rounds.csv")
    rounds = rounds.sort_values("round")
    names = [f"r{int(r)}" for r in rounds["round"]]
    positions = range(len(names))
    fig = _canvas((9.0, 4.2))
    left, right = fig.subplots(1, 2)
    width = 0.38
    for k, (column, label, colour) in enumerate(COUNTS[:2]):
        shift = (k - 0.5) * width
        xs = [p + shift for p in positions]
        bars = left.bar(xs, rounds[column], width, color=colour, label=label)
        left.bar_label(bars, fontsize=8)
    left.set_ylabel("elements")
    left.legend(loc="upper left")
    column, label, colour = COUNTS[2]
    bars = right.bar(positions, rounds[column], 0.5, color=colour, label=label)
    right.bar_label(bars, fontsize=8)
    right.set_ylabel("samples")
    for ax, top in ((left, rounds["total_elements"].max()), (right, rounds["samples"].max())):
        ax.set_xticks(list(positions), names)
        ax.set_xlim(-0.8, len(names) - 0.2)  # one round is a bar, not the whole panel
        ax.set_ylim(0, 1.4 * max(float(top), 1.0))  # room for the labels and the legend
        ax.set_xlabel("self-evolution round")
        ax.grid(True, axis="y", alpha=0.3)
    fig.suptitle("Table 6: elements meshed, valid elements and samples per round")
    fig.tight_layout()
    return fig


def read_rounds_table(data: Path) -> pd.DataFrame | None:
    """Table 6's rows: ``eval/rounds.csv``, else the rounds' summaries; None when neither."""
    table = data / "eval" / "rounds.csv"
    if table.is_file():
        return _read_csv(table)
    rows = []
    for path in sorted(data.glob("evolve/r*/summary.json")):
        try:
            rows.append(json.loads(path.read_text(encoding="utf-8")))
        except (OSError, ValueError) as exc:
            raise InputError(f"cannot read {path}: {exc}") from None
    return pd.DataFrame(rows) if rows else None


def write_figures(data: Path, out: Path, window: int = 100) -> tuple[list[Path], list[str]]:
    """Write the figures whose data is under ``data`` into ``out``: the files written, and
    one line for each figure left out for want of its data."""
    written, missing = [], []
    curve_path = data / "a2c" / "curve.csv"
    if curve_path.is_file():
        written.append(_save(fig25(_read_csv(curve_path), window), out / "fig25_a2c_elements.png"))
    else:
        missing.append(f"no {curve_path}: Fig. 25 left out (run the a2c_sampling stage)")
    rounds = read_rounds_table(data)
    if rounds is not None and len(rounds):
        written.append(_save(table6(rounds), out / "table6_rounds.png"))
    else:
        missing.append(f"no {data / 'eval' / 'rounds.csv'} nor evolution rounds: Table 6 left out")
    return written, missing


def available(data: Path) -> bool:
    """Whether ``data`` holds anything :func:`write_figures` can draw."""
    return (data / "a2c" / "curve.csv").is_file() or (
        (data / "eval" / "rounds.csv").is_file() or any(data.glob("evolve/r*/summary.json"))
    )


def _canvas(size: tuple[float, float]) -> Figure:
    fig = Figure(figsize=size)
    FigureCanvasAgg(fig)
    return fig


def _save(fig: Figure, path: Path) -> Path:
    atomic_write(path, lambda tmp: fig.savefig(tmp, format="png", dpi=150))
    return path


def _read_csv(path: Path) -> pd.DataFrame:
    try:
        return pd.read_csv(path)
    except (OSError, ValueError) as exc:  # pandas' parser errors are ValueErrors
        raise InputError(f"cannot read {path}: {' '.join(str(exc).split())}") from None


def _require(frame: pd.DataFrame, columns: list[str], what: str) -> None:
    gone = [c for c in columns if c not in frame.columns]
    if gone:
        raise InputError(f"{what} has no column {gone[0]} (a table of another version?)")
