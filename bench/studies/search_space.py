"""The search space of a tuning study: ``--search NAME=LO:HI[:log]`` over AdapterConfig numbers.

Any AdapterConfig field whose type is ``float`` or ``int`` can be searched (beta, the delta
thresholds, the stage weights, iteration counts, ...); booleans, strings and tuples cannot. Both
ends must be values the config accepts (``AdapterConfig.__post_init__`` decides: ``beta >= 0``,
``delta_root > 0``, ``blend_prev < 1``, ...), LO < HI, and a log range needs LO > 0. Integer
fields take whole-number bounds and are sampled as integers.
"""

from __future__ import annotations

import dataclasses
import itertools
import math
from dataclasses import dataclass
from typing import Any

from adapter.config import AdapterConfig
from adapter.errors import ConfigError
from bench.studies.tune import TuneError

BAD_FORMAT = "--search {item!r}: expected NAME=LO:HI or NAME=LO:HI:log"
UNKNOWN_PARAM = "--search {item!r}: unknown parameter {name!r}; searchable: {names}"
NOT_A_NUMBER = "--search {item!r}: {which} {text!r} is not a finite number"
NOT_WHOLE = "--search {item!r}: {name} is an integer parameter, LO and HI must be whole numbers"
LO_NOT_BELOW_HI = "--search {item!r}: LO must be < HI"
LOG_NEEDS_POSITIVE = "--search {item!r}: a log range needs LO > 0"
OUT_OF_RANGE = "--search {item!r}: {which} = {value} is outside what the config accepts ({why})"
TWICE = "--search {name}: given twice"
JOINTLY_INVALID = "--search: the corner {corner} of the ranges is not a valid config ({why})"


@dataclass(frozen=True)
class SearchParam:
    """One searched parameter: [low, high], log-uniform or uniform, integer or float."""

    name: str
    low: float
    high: float
    log: bool = False
    integer: bool = False

    def text(self) -> str:
        """The ``--search`` form of the range."""
        lo, hi = (int(self.low), int(self.high)) if self.integer else (self.low, self.high)
        return f"{self.name}={lo}:{hi}" + (":log" if self.log else "")

    def suggest(self, trial) -> float | int:
        """This parameter's value for an Optuna trial."""
        if self.integer:
            return trial.suggest_int(self.name, int(self.low), int(self.high), log=self.log)
        return trial.suggest_float(self.name, self.low, self.high, log=self.log)


def searchable() -> dict[str, type]:
    """AdapterConfig fields that can be searched, name -> float or int."""
    out: dict[str, type] = {}
    for f in dataclasses.fields(AdapterConfig):
        kind = {"float": float, "int": int}.get(str(f.type))
        if kind is not None and not isinstance(f.default, bool):
            out[f.name] = kind
    return out


def parse_search(items: list[str], base: AdapterConfig | None = None) -> tuple[SearchParam, ...]:
    """SearchParams of ``--search`` items, each end checked on ``base`` (default: the paper's
    config); TuneError with one of the messages above."""
    base = base or AdapterConfig()
    kinds = searchable()
    out: list[SearchParam] = []
    for item in items:
        name, eq, rng = item.partition("=")
        name = name.strip()
        parts = [s.strip() for s in rng.split(":")]
        if not eq or not name or len(parts) not in (2, 3) or (len(parts) == 3 and
                                                             parts[2] != "log"):
            raise TuneError(BAD_FORMAT.format(item=item))
        if name not in kinds:
            raise TuneError(UNKNOWN_PARAM.format(item=item, name=name,
                                                 names=", ".join(sorted(kinds))))
        if any(p.name == name for p in out):
            raise TuneError(TWICE.format(name=name))
        lo, hi = (_number(item, w, t) for w, t in (("LO", parts[0]), ("HI", parts[1])))
        integer = kinds[name] is int
        if integer and (lo != int(lo) or hi != int(hi)):
            raise TuneError(NOT_WHOLE.format(item=item, name=name))
        if not lo < hi:
            raise TuneError(LO_NOT_BELOW_HI.format(item=item))
        log = len(parts) == 3
        if log and lo <= 0:
            raise TuneError(LOG_NEEDS_POSITIVE.format(item=item))
        for which, v in (("LO", lo), ("HI", hi)):
            why = _invalid(base, {name: int(v) if integer else v})
            if why:
                raise TuneError(OUT_OF_RANGE.format(item=item, which=which, value=_g(v), why=why))
        out.append(SearchParam(name, lo, hi, log, integer))
    _check_corners(base, out)
    return tuple(out)


def _number(item: str, which: str, text: str) -> float:
    try:
        v = float(text)
    except ValueError:
        v = math.nan
    if not math.isfinite(v):
        raise TuneError(NOT_A_NUMBER.format(item=item, which=which, text=text))
    return v


def _g(v: float) -> str:
    return str(int(v)) if v == int(v) else repr(v)


def _invalid(base: AdapterConfig, values: dict[str, Any]) -> str:
    """Why ``base`` with ``values`` is not a valid config ('' if it is)."""
    try:
        base.replace(**values)
    except ConfigError as e:
        return str(e).removeprefix("config: ")
    return ""


def _check_corners(base: AdapterConfig, params: list[SearchParam]) -> None:
    """Rules over several fields (e.g. lambda_g + lambda_o_root > 0): every corner of the box
    (at most 2^8 of them) must be a valid config; the rules are monotone in each field."""
    if len(params) < 2:
        return
    chosen = params[:8]
    for corner in itertools.product(*[(p.low, p.high) for p in chosen]):
        values = {p.name: int(v) if p.integer else v for p, v in zip(chosen, corner,
                                                                      strict=True)}
        why = _invalid(base, values)
        if why:
            text = ", ".join(f"{k}={_g(v)}" for k, v in values.items())
            raise TuneError(JOINTLY_INVALID.format(corner=text, why=why))
