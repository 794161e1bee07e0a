"""The pipeline's configuration: the library's own config dataclasses, one section each.

``params.yaml`` (composed from ``conf/`` by Hydra, as ``dvc exp run`` does) has one section
per config class, and that class is its schema: each parameter has one default, where the
library defines it.

======================  ==========================================================
section                 schema
======================  ==========================================================
``a2c``                 :class:`freemesh.learn.a2c.A2CConfig` (with its ``tolerances``)
``extraction``          :class:`freemesh.learn.experience.ExtractionConfig`
``fnn``                 :class:`freemesh.learn.fnn.FNNConfig`
``evolve``              :class:`freemesh.learn.evolve.EvolveConfig`
``mesher``              :class:`freemesh.extraction.mesher.MesherConfig` (tolerances, ladder)
``evaluate``            :class:`freemesh.assess.evaluation.EvalConfig`
``baselines``           :class:`freemesh.assess.baselines.BaselinesConfig`
======================  ==========================================================

plus ``profile`` (its name), and ``evolve_rounds``/``final_round``, which give dvc.yaml's
chain of evolution rounds (each round names its predecessor's folder).

:func:`validate` builds the dataclasses from a composed config: an unknown key, a value of the
wrong type or outside its set stops it with one line naming the key (:class:`ConfigError`). A
stage loads only the sections it reads (:func:`load_sections`, the same sections its
``params:`` list in dvc.yaml), and a section's class is imported only then, so a stage's code
dependencies stay the modules it really runs.
``conf/<section>/default.yaml`` is written from the dataclass defaults
(``python -m freemesh.pipeline.config --write-conf``) and a test keeps the two equal, so the
defaults live in one place; profiles (``conf/profile/``) override some of them.
"""

from __future__ import annotations

import dataclasses
import hashlib
import importlib
import inspect
import re
import sys
import types
import typing
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal

import yaml

from freemesh.errors import ConfigError

#: Each section's schema, imported only when the section is loaded.
SCHEMA = {
    "a2c": "freemesh.learn.a2c:A2CConfig",
    "extraction": "freemesh.learn.experience:ExtractionConfig",
    "fnn": "freemesh.learn.fnn:FNNConfig",
    "evolve": "freemesh.learn.evolve:EvolveConfig",
    "mesher": "freemesh.extraction.mesher:MesherConfig",
    "evaluate": "freemesh.assess.evaluation:EvalConfig",
    "baselines": "freemesh.assess.baselines:BaselinesConfig",
}
#: Top-level keys besides the sections.
OTHER_KEYS = ("profile", "evolve_rounds", "final_round")


def section_class(name: str) -> type:
    module, _, cls = SCHEMA[name].partition(":")
    return getattr(importlib.import_module(module), cls)


@dataclass(frozen=True)
class RoundRef:
    round: int
    prev: str  #: the previous round's folder (data/fnn for round 1)


@dataclass(frozen=True)
class Params:
    """Validated parameters: ``params.<section>`` is that section's dataclass."""

    profile: str
    sections: dict[str, Any]
    #: The rounds of dvc.yaml's ``evolve`` foreach: each names its predecessor's folder.
    evolve_rounds: dict[str, RoundRef]
    final_round: str

    def __getattr__(self, name: str) -> Any:
        sections = self.__dict__.get("sections", {})
        if name in sections:
            return sections[name]
        raise AttributeError(f"no section {name!r} was loaded")


# ---------------------------------------------------------------------------------------------
# Building dataclasses from plain data


def build(cls: type, data: Any, where: str = "") -> Any:
    """An instance of dataclass ``cls`` from a mapping; missing keys take their defaults."""
    if data is None:
        data = {}
    if not isinstance(data, dict):
        raise ConfigError(f"bad parameter {where or 'params'}: expected a mapping of settings")
    hints = typing.get_type_hints(cls)
    names = [f.name for f in dataclasses.fields(cls)]
    unknown = sorted(set(data) - set(names))
    if unknown:
        raise ConfigError(
            f"unknown parameter {_join(where, str(unknown[0]))} (known: {', '.join(names)})"
        )
    values = {k: _convert(hints[k], v, _join(where, k)) for k, v in data.items()}
    try:
        return cls(**values)
    except (TypeError, ValueError) as exc:
        raise ConfigError(f"bad parameter {where or 'params'}: {exc}") from None


def _join(where: str, key: str) -> str:
    return f"{where}.{key}" if where else key


def _convert(tp: Any, value: Any, where: str) -> Any:
    origin, args = typing.get_origin(tp), typing.get_args(tp)
    if dataclasses.is_dataclass(tp):
        return build(tp, value, where)
    if origin in (typing.Union, types.UnionType):
        if value is None and type(None) in args:
            return None
        options = [a for a in args if a is not type(None)]
        errors = []
        for option in options:
            try:
                return _convert(option, value, where)
            except ConfigError as exc:
                errors.append(str(exc))
        raise ConfigError(errors[0])
    if origin is Literal:
        if value not in args:
            allowed = ", ".join(repr(a) for a in args)
            raise ConfigError(f"bad parameter {where}: {value!r} is not one of {allowed}")
        return value
    if origin in (tuple, list):
        if not isinstance(value, list | tuple):
            raise ConfigError(f"bad parameter {where}: expected a list, got {value!r}")
        item = args[0] if args else Any  # tuple[X, ...] or list[X]
        items = [_convert(item, v, f"{where}[{i}]") for i, v in enumerate(value)]
        return tuple(items) if origin is tuple else items
    if origin is dict:
        if not isinstance(value, dict):
            raise ConfigError(f"bad parameter {where}: expected a mapping, got {value!r}")
        return {str(k): _convert(args[1], v, f"{where}.{k}") for k, v in value.items()}
    return _scalar(tp, value, where)


def _scalar(tp: Any, value: Any, where: str) -> Any:
    if tp is Any:
        return value
    if tp is bool:
        ok = isinstance(value, bool)
    elif tp is int:
        ok = isinstance(value, int) and not isinstance(value, bool)
    elif tp is float:
        ok = isinstance(value, int | float) and not isinstance(value, bool)
        value = float(value) if ok else value
    elif tp is str:
        ok = isinstance(value, str)
    else:  # pragma: no cover - a field type the schema does not use
        raise ConfigError(f"bad parameter {where}: unsupported type {tp!r}")
    if not ok:
        raise ConfigError(f"bad parameter {where}: expected {tp.__name__}, got {value!r}")
    return value


def plain(obj: Any) -> Any:
    """A dataclass (or anything inside one) as YAML/JSON-ready dicts, lists and scalars."""
    if dataclasses.is_dataclass(obj):
        return {f.name: plain(getattr(obj, f.name)) for f in dataclasses.fields(obj)}
    if isinstance(obj, dict):
        return {k: plain(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [plain(v) for v in obj]
    return obj


# ---------------------------------------------------------------------------------------------
# params.yaml


def validate(raw: Any, sections: tuple[str, ...] = tuple(SCHEMA)) -> Params:
    """Check a composed config (a dict) against the schema; build ``sections`` of it."""
    if not isinstance(raw, dict):
        raise ConfigError("params: expected a mapping of sections")
    unknown = sorted(set(raw) - set(SCHEMA) - set(OTHER_KEYS))
    if unknown:
        known = ", ".join((*SCHEMA, *OTHER_KEYS))
        raise ConfigError(f"unknown parameter {unknown[0]} (known: {known})")
    built = {name: build(section_class(name), raw.get(name), name) for name in sections}
    rounds = _convert(dict[str, RoundRef], raw.get("evolve_rounds") or {}, "evolve_rounds")
    final = _scalar(str, raw.get("final_round", "r3"), "final_round")
    profile = _scalar(str, raw.get("profile", "default"), "profile")
    evolve = built.get("evolve")
    if evolve is not None and rounds and (len(rounds) != evolve.rounds or final not in rounds):
        raise ConfigError(
            f"evolve_rounds lists {len(rounds)} round(s) and final_round is {final!r}, "
            f"but evolve.rounds is {evolve.rounds}"
        )
    return Params(profile, built, rounds, final)


def load_params(
    path: str | Path = "params.yaml", sections: tuple[str, ...] = tuple(SCHEMA)
) -> Params:
    """``params.yaml`` read and validated (only ``sections`` built)."""
    return validate(read_raw(path), sections)


def load_sections(*names: str, path: str | Path = "params.yaml") -> tuple:
    """The named sections of ``params.yaml``, validated, in that order."""
    params = load_params(path, names)
    return tuple(params.sections[n] for n in names)


def read_raw(path: str | Path = "params.yaml") -> dict:
    p = Path(path)
    try:
        raw = yaml.safe_load(p.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise ConfigError(f"{p} not found") from None
    except yaml.YAMLError as exc:
        raise ConfigError(f"{p} is not YAML: {str(exc).splitlines()[0]}") from None
    return raw or {}


def params_hash(path: str | Path = "params.yaml") -> str:
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()[:12]


def compose(overrides: list[str] | None = None, config_dir: str | Path = "conf") -> dict:
    """``conf/`` composed as ``dvc exp run`` composes it, validated, as a plain dict."""
    from hydra import compose as hydra_compose
    from hydra import initialize_config_dir
    from omegaconf import OmegaConf

    with initialize_config_dir(config_dir=str(Path(config_dir).resolve()), version_base=None):
        cfg = hydra_compose(config_name="config", overrides=list(overrides or []))
    raw = OmegaConf.to_container(cfg, resolve=True)
    validate(raw)
    return raw


# ---------------------------------------------------------------------------------------------
# conf/<section>/default.yaml from the dataclass defaults


def default_yaml(section: str) -> str:
    """``conf/<section>/default.yaml``: the section's defaults, each with its comment."""
    cls = section_class(section)
    lines = [
        f"# The defaults of {cls.__module__}.{cls.__qualname__}, written by",
        "# `python -m freemesh.pipeline.config --write-conf`: change them there, not here.",
    ]
    lines += _yaml_lines(cls, plain(cls()), 0)
    return "\n".join(lines) + "\n"


def _yaml_lines(cls: type, values: dict, indent: int) -> list[str]:
    comments = _field_comments(cls)
    hints = typing.get_type_hints(cls)
    pad = " " * indent
    out = []
    for name, value in values.items():
        note = comments.get(name)
        if note:
            out += [f"{pad}# {line}" for line in note]
        tp = hints[name]
        if dataclasses.is_dataclass(tp):
            out.append(f"{pad}{name}:")
            out += _yaml_lines(tp, value, indent + 2)
        else:
            text = yaml.safe_dump({name: value}, default_flow_style=True, width=10_000).strip()
            text = text.removeprefix("{").removesuffix("}")
            if len(pad + text) > 100:  # a long list: one item a line
                text = yaml.safe_dump({name: value}, default_flow_style=False, width=10_000)
                text = text.strip().replace("\n", "\n" + pad)
            out.append(pad + text)
    return out


def _field_comments(cls: type) -> dict[str, list[str]]:
    """The ``#:`` comments of a dataclass's fields (on the lines above or after the field)."""
    out: dict[str, list[str]] = {}
    pending: list[str] = []
    for line in inspect.getsource(cls).splitlines():
        s = line.strip()
        if s.startswith("#:"):
            pending.append(s[2:].strip())
            continue
        m = re.match(r"(\w+)\s*:", s)
        if m and not s.startswith(("def ", "class ", "@", "return")):
            trailing = s.split("#:", 1)[1].strip() if "#:" in s else ""
            notes = pending + ([trailing] if trailing else [])
            if notes:
                out[m.group(1)] = notes
        pending = []
    return out


def write_conf(config_dir: str | Path = "conf") -> list[Path]:
    written = []
    for section in SCHEMA:
        path = Path(config_dir) / section / "default.yaml"
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(default_yaml(section), encoding="utf-8")
        written.append(path)
    return written


def main(argv: list[str] | None = None) -> None:
    """``python -m freemesh.pipeline.config [OVERRIDE ...]``: write params.yaml composed from
    conf/ (as ``dvc exp run`` does); ``--write-conf``: conf/*/default.yaml from the schema."""
    args = sys.argv[1:] if argv is None else argv
    if any(a in ("-h", "--help") for a in args):
        print(" ".join(main.__doc__.split()))
        return
    if args == ["--write-conf"]:
        for path in write_conf():
            print(f"wrote {path}")
        return
    try:
        raw = compose(args)
    except ConfigError as exc:
        raise SystemExit(f"error: {exc}") from None
    text = yaml.safe_dump(raw, sort_keys=False)
    Path("params.yaml").write_text(
        "# Composed from conf/ by `python -m freemesh.pipeline.config` (as `dvc exp run` does).\n"
        + text
    )


if __name__ == "__main__":
    main()
