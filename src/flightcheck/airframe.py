"""Airframe cards: ``<name>/airframe.toml`` in an aircraft folder → ``Airframe`` records.

A card names a JSBSim model (one bundled with the jsbsim package, or ``<name>/<name>.xml`` kept in
the card's own folder, JSBSim's aircraft layout) and gives what the planner, the autopilot and
the checks need: speeds, bank and roll-rate limits, the turn-rate limit (derived as g·tanφ/V when
the card gives none), range, the trim altitude band, autopilot gains and tracking limits, and
how the model is set up before its trim (``[startup]``: properties to write, a settle time;
``[[engine]]``: each engine's throttle scale, mixture and propeller), and what it flies on
(``[endurance]``, ``endurance.Endurance``: the usable fuel or battery energy and its measured
use against airspeed, altitude and bank; a card without it is not fuel-checked). Property names
are checked against the model when it is loaded (``flight.fdm``), not here: the core imports no
JSBSim. Parsing is strict: an unknown key or a bad value is an ``AirframeError`` naming the card
and key. docs/airframes.md describes every key.

Cards are looked up in the directories of ``$FLIGHTCHECK_AIRCRAFT_PATH`` (``os.pathsep``
separated), then among the cards shipped in the package (``flightcheck/aircraft/``, package data
read through ``importlib.resources``). ``get_airframe`` caches what it read;
``resolve_airframe`` applies a scenario's ``[airframe]`` overrides (which card a scenario's
vehicle flies is ``scenario.airframes.vehicle_airframe``). ``G_MPS2`` is the package's one value
of gravity.
"""

from __future__ import annotations

import atexit
import contextlib
import dataclasses
import functools
import importlib.resources
import math
import os
import tomllib
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from .endurance import Endurance, EnduranceError, endurance_from_record, parse_endurance
from .errors import InputError

G_MPS2 = 9.80665


class AirframeError(InputError):
    """Unknown airframe or a card with a bad value (one line for the CLI)."""


@dataclass(frozen=True)
class EngineSetup:
    """One engine of the model, as the card sets it up (``[[engine]]``, in the model's order)."""

    throttle_scale: float = 1.0  # JSBSim throttle command = scale × the autopilot's throttle 0–1
    mixture: float | None = None  # fcs/mixture-cmd-norm at start-up (piston engines)
    propeller: float | None = None  # fcs/advance-cmd-norm at start-up (variable-pitch propellers)


@dataclass(frozen=True)
class Airframe:
    """One aircraft type. Every numeric field may be overridden by a scenario's ``[airframe]``."""

    name: str
    cruise_mps: float
    min_speed_mps: float
    max_speed_mps: float
    max_bank_deg: float
    range_m: float
    turn_rate_limit_dps_given: float | None = None  # from the card; None → derived
    # --- model ---
    model: str = "c172x"  # JSBSim model name
    model_dir: str = ""  # folder holding <model>/<model>.xml; "" = jsbsim's bundled aircraft
    # --- start-up (before the trim): properties written in order, then settle_s of flight ---
    startup: tuple[tuple[str, float], ...] = ()
    settle_s: float = 0.0
    engines: tuple[EngineSetup, ...] = ()  # () = every engine at scale 1, mixture 1 (the default)
    # --- limits ---
    roll_rate_limit_dps: float = 15.0
    turn_reserve: float = 0.2  # fraction of the turn capability the planner leaves for tracking
    trim_alt_min_m: float = 0.0
    trim_alt_max_m: float = 3000.0
    stall_alpha_deg: float = 16.0
    # --- tracking limits the checks apply once a segment is captured ---
    max_xtrack_leg_m: float = 25.0
    max_xtrack_arc_m: float = 50.0
    # --- autopilot gains (see docs/flight.md) ---
    l1_period_s: float = 18.0
    l1_damping: float = 0.75
    roll_kp: float = 4.0  # aileron per rad of bank error
    roll_ki: float = 0.5  # aileron per rad·s
    roll_kd: float = 0.5  # aileron per rad/s of roll rate
    roll_lag_s: float = 0.5  # lag of the bank behind its command (feed-forward lead)
    yaw_kbeta: float = 4.0  # rudder per rad of sideslip
    yaw_kibeta: float = 2.0  # rudder per rad·s of sideslip
    yaw_kr: float = 3.0  # rudder per rad/s of yaw rate beyond the coordinated g·sinφ/V
    yaw_kroll: float = 0.5  # rudder per rad/s of roll rate (cancels the roll's adverse yaw)
    pitch_kp: float = 3.0  # elevator per rad of pitch error
    pitch_ki: float = 0.5  # elevator per rad·s of pitch error
    pitch_kd: float = 1.0  # elevator per rad/s of pitch rate
    alt_kp: float = 0.25  # climb rate (m/s) per m of altitude error
    climb_kp: float = 0.03  # pitch (rad) per m/s of climb-rate error
    climb_ki: float = 0.01  # pitch (rad) per m of climb-rate error integral
    max_climb_mps: float = 4.0
    max_pitch_deg: float = 15.0
    speed_kp: float = 0.08  # throttle per m/s
    speed_ki: float = 0.02  # throttle per m
    toa_min_time_s: float = 10.0  # below this time to go, the ToA law holds its last command
    toa_catch_up_s: float = 60.0  # the ToA law makes up a schedule error within this time
    energy_kv: float = 2.0  # sink rate (m/s) per m/s of airspeed short of its command at full power
    # the dynamic pressure the surface gains were derived at (flight/autopilot.py's gain
    # schedule: every surface gain × q̄_ref/q̄, bounded); 0: the gains are not scheduled
    qbar_ref_pa: float = 0.0
    # the loop type: "conventional" (the surfaces move the aircraft) or "fbw", for a model whose
    # flight-control system takes the aileron as a roll-rate and the elevator as a load-factor
    # command (the f16): the autopilot then commands a roll rate and a load factor
    loop: str = "conventional"
    fbw_roll_rate_dps: float = 0.0  # fbw: the FCS's roll rate per unit aileron
    fbw_g_per_unit: float = 0.0  # fbw: its load-factor change per unit nose-up elevator (at q̄_ref)
    bank_kp: float = 2.0  # fbw: roll-rate command (rad/s) per rad of bank error
    gamma_kp: float = 0.5  # fbw: flight-path-angle rate (rad/s) per rad of flight-path error
    gamma_ki: float = 0.05  # fbw: … per rad·s of it
    # what it flies on and how fast it uses it (the card's [endurance]); None: not measured
    endurance: Endurance | None = None

    @functools.cached_property
    def _g_tan_max_bank(self) -> float:
        """g·tan(φmax), the derived turn-rate limit's ω·V (computed once: the autopilot asks for
        the limit twice a control step)."""
        return G_MPS2 * math.tan(math.radians(self.max_bank_deg))

    @functools.cached_property
    def _max_bank_rad(self) -> float:
        return math.radians(self.max_bank_deg)

    def turn_rate_limit_dps(self, speed_mps: float) -> float:
        """Turn-rate limit at ``speed_mps``: the card's value, else g·tan(φmax)/V."""
        if self.turn_rate_limit_dps_given is not None:
            return self.turn_rate_limit_dps_given
        return math.degrees(self._g_tan_max_bank / speed_mps)

    def min_turn_radius_m(self, speed_mps: float) -> float:
        """Smallest radius the planner may use at ``speed_mps``.

        The radius both the bank and the turn-rate limits allow, enlarged so the arc needs only
        ``1 − turn_reserve`` of the turn capability: the autopilot keeps the rest to correct
        cross-track error without exceeding either limit.
        """
        omega = math.radians(self.turn_rate_limit_dps(speed_mps))
        r_bank = speed_mps**2 / (G_MPS2 * math.tan(math.radians(self.max_bank_deg)))
        return max(speed_mps / omega, r_bank) / (1.0 - self.turn_reserve)

    def max_bank_rad(self, speed_mps: float, *, limit_turn_rate: bool = True) -> float:
        """The bank the autopilot may command: min(max bank, bank giving the turn-rate limit)."""
        phi = self._max_bank_rad
        if limit_turn_rate and speed_mps > 0.0:
            omega = math.radians(self.turn_rate_limit_dps(speed_mps))
            phi = min(phi, math.atan(omega * speed_mps / G_MPS2))
        return phi

    @property
    def model_path(self) -> str | None:
        """The aircraft folder to hand JSBSim (``set_aircraft_path``), None for bundled models."""
        return self.model_dir or None


# Card layout: table → keys (each an Airframe field, except the [model] names; [startup] and
# [[engine]] are read by _startup and _engines).
_SECTIONS: dict[str, tuple[str, ...]] = {
    "model": ("jsbsim", "dir"),
    "startup": ("settle_s", "properties"),
    "engine": ("throttle_scale", "mixture", "propeller"),
    "performance": (
        "cruise_mps",
        "min_speed_mps",
        "max_speed_mps",
        "range_m",
        "trim_alt_min_m",
        "trim_alt_max_m",
        "stall_alpha_deg",
    ),
    "limits": ("max_bank_deg", "roll_rate_limit_dps", "turn_rate_limit_dps", "turn_reserve"),
    "tracking": ("max_xtrack_leg_m", "max_xtrack_arc_m"),
    "endurance": (),  # its keys are endurance.py's (parse_endurance)
    "autopilot": (
        "l1_period_s",
        "l1_damping",
        "roll_kp",
        "roll_ki",
        "roll_kd",
        "roll_lag_s",
        "yaw_kbeta",
        "yaw_kibeta",
        "yaw_kr",
        "yaw_kroll",
        "pitch_kp",
        "pitch_ki",
        "pitch_kd",
        "alt_kp",
        "climb_kp",
        "climb_ki",
        "max_climb_mps",
        "max_pitch_deg",
        "speed_kp",
        "speed_ki",
        "toa_min_time_s",
        "toa_catch_up_s",
        "energy_kv",
        "qbar_ref_pa",
        "loop",
        "fbw_roll_rate_dps",
        "fbw_g_per_unit",
        "bank_kp",
        "gamma_kp",
        "gamma_ki",
    ),
}


def card_keys(table: str) -> tuple[str, ...]:
    """The keys of one card table, in the card's order (what a card writer lays out)."""
    return _SECTIONS[table]


_REQUIRED = ("cruise_mps", "min_speed_mps", "max_speed_mps", "range_m", "max_bank_deg")
_ALIASES: dict[str, str] = {"turn_rate_limit_dps": "turn_rate_limit_dps_given"}
_NOT_NUMERIC = ("name", "model", "model_dir", "startup", "settle_s", "engines", "loop", "endurance")
LOOPS = ("conventional", "fbw")
_NUMERIC = tuple(f.name for f in dataclasses.fields(Airframe) if f.name not in _NOT_NUMERIC)


@functools.cache
def shipped_aircraft() -> Path:
    """The folder of the cards shipped in the package (``flightcheck/aircraft/``), on disk,
    where JSBSim can load a card's own model: for an installed or an editable package, the
    package data's own folder (``as_file`` would extract it from a zipped one, Python ≥ 3.12)."""
    cards = importlib.resources.files(__package__ or "flightcheck") / "aircraft"
    stack = contextlib.ExitStack()
    atexit.register(stack.close)
    return Path(stack.enter_context(importlib.resources.as_file(cards)))


def search_path() -> tuple[Path, ...]:
    """Directories searched for ``<name>/airframe.toml``, in order."""
    env = os.environ.get("FLIGHTCHECK_AIRCRAFT_PATH", "")
    dirs = [Path(p) for p in env.split(os.pathsep) if p]
    return (*dirs, shipped_aircraft())


def card_paths() -> dict[str, Path]:
    """Every card found, name → the card that wins (the first on the search path), by name."""
    found: dict[str, Path] = {}
    for base in search_path():
        if not base.is_dir():
            continue
        for d in sorted(base.iterdir()):
            card = d / "airframe.toml"
            if card.is_file() and d.name not in found:
                found[d.name] = card
    return dict(sorted(found.items()))


def known_airframes() -> tuple[str, ...]:
    return tuple(card_paths())


def card_path(name: str) -> Path:
    for base in search_path():
        path = base / name / "airframe.toml"
        if path.is_file():
            return path
    known = ", ".join(known_airframes()) or "none"
    raise AirframeError(f'unknown airframe "{name}" (known: {known})')


def _number(path: Path, key: str, value: Any) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise AirframeError(f"{path}: {key}: expected a number, got {value!r}")
    if not math.isfinite(value):
        raise AirframeError(f"{path}: {key}: must be finite")
    return float(value)


def parse_card(text: str, path: Path, name: str) -> Airframe:
    """Parse and validate one card's TOML text."""
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise AirframeError(f"{path}: not valid TOML ({exc})") from None
    values: dict[str, Any] = {"name": name}
    for section, table in data.items():
        if section not in _SECTIONS:
            raise AirframeError(f"{path}: {section}: unknown table")
        if section == "engine":
            values["engines"] = _engines(path, table)
            continue
        if not isinstance(table, dict):
            raise AirframeError(f"{path}: {section}: expected a table")
        if section == "startup":
            values.update(_startup(path, table))
        elif section == "endurance":
            try:
                values["endurance"] = parse_endurance(table)
            except EnduranceError as exc:
                raise AirframeError(f"{path}: endurance.{exc}") from None
        else:
            values.update(_section(path, section, table))
    for key in _REQUIRED:
        if key not in values:
            raise AirframeError(f"{path}: {key}: missing")
    card = Airframe(**values)
    _validate(card, str(path))
    return card


def _section(path: Path, section: str, table: dict[str, Any]) -> dict[str, Any]:
    """The ``Airframe`` fields one plain table of a card gives (``[model]``, ``[performance]``,
    ``[limits]``, ``[tracking]``, ``[autopilot]``), each checked."""
    out: dict[str, Any] = {}
    for key, value in table.items():
        if key not in _SECTIONS[section]:
            raise AirframeError(f"{path}: {section}.{key}: unknown key")
        if (section, key) == ("autopilot", "loop"):
            if value not in LOOPS:
                raise AirframeError(
                    f"{path}: autopilot.loop: expected one of {', '.join(LOOPS)}, got {value!r}"
                )
            out["loop"] = value
        elif section == "model":
            out.update(_model_key(path, key, value))
        else:
            out[_ALIASES.get(str(key), str(key))] = _number(path, f"{section}.{key}", value)
    return out


def _model_key(path: Path, key: str, value: Any) -> dict[str, str]:
    """``[model]``: the JSBSim model's name (``jsbsim``) or its folder (``dir``, relative to the
    card, which must exist)."""
    if not isinstance(value, str) or (key == "jsbsim" and not value):
        raise AirframeError(f"{path}: model.{key}: expected a non-empty string")
    if key == "jsbsim":
        return {"model": value}
    folder = (path.parent / value).resolve()
    if not folder.is_dir():
        raise AirframeError(f"{path}: model.dir: no folder {folder}")
    return {"model_dir": str(folder)}


def _startup(path: Path, table: dict[str, Any]) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for key, value in table.items():
        if key == "settle_s":
            out["settle_s"] = _number(path, "startup.settle_s", value)
        elif key == "properties":
            if not isinstance(value, dict):
                raise AirframeError(f"{path}: startup.properties: expected a table")
            pairs = []
            for prop, v in value.items():
                if not prop or any(c.isspace() for c in prop):
                    raise AirframeError(f'{path}: startup.properties."{prop}": not a property')
                pairs.append((prop, _number(path, f'startup.properties."{prop}"', v)))
            out["startup"] = tuple(pairs)
        else:
            raise AirframeError(f"{path}: startup.{key}: unknown key")
    return out


def _engines(path: Path, tables: Any) -> tuple[EngineSetup, ...]:
    if not isinstance(tables, list) or not all(isinstance(t, dict) for t in tables):
        raise AirframeError(f"{path}: engine: expected [[engine]] tables")
    engines = []
    for i, table in enumerate(tables):
        values: dict[str, float] = {}
        for key, value in table.items():
            if key not in _SECTIONS["engine"]:
                raise AirframeError(f"{path}: engine[{i}].{key}: unknown key")
            values[key] = _number(path, f"engine[{i}].{key}", value)
        engine = EngineSetup(**values)
        if engine.throttle_scale <= 0.0:
            raise AirframeError(f"{path}: engine[{i}].throttle_scale: must be > 0")
        for key in ("mixture", "propeller"):
            v = getattr(engine, key)
            if v is not None and not 0.0 <= v <= 1.0:
                raise AirframeError(f"{path}: engine[{i}].{key}: must be within [0, 1]")
        engines.append(engine)
    return tuple(engines)


def _validate(card: Airframe, where: str) -> None:
    def bad(key: str, what: str) -> AirframeError:
        return AirframeError(f"{where}: {key}: {what}")

    if not 0.0 < card.min_speed_mps <= card.cruise_mps <= card.max_speed_mps:
        raise bad("performance", "needs 0 < min_speed_mps <= cruise_mps <= max_speed_mps")
    if not 0.0 < card.max_bank_deg < 90.0:
        raise bad("limits.max_bank_deg", "must be within (0, 90)")
    if card.turn_rate_limit_dps_given is not None and card.turn_rate_limit_dps_given <= 0.0:
        raise bad("limits.turn_rate_limit_dps", "must be > 0")
    if not 0.0 <= card.turn_reserve < 1.0:
        raise bad("limits.turn_reserve", "must be within [0, 1)")
    if card.qbar_ref_pa < 0.0:
        raise bad("autopilot.qbar_ref_pa", "must be >= 0 (0: the gains are not scheduled)")
    if card.loop == "fbw":
        for key in ("fbw_roll_rate_dps", "fbw_g_per_unit"):
            if not getattr(card, key) > 0.0:
                raise bad(f"autopilot.{key}", 'must be > 0 for loop = "fbw"')
    if card.settle_s < 0.0:
        raise bad("startup.settle_s", "must be >= 0")
    if card.trim_alt_min_m >= card.trim_alt_max_m:
        raise bad("performance.trim_alt_max_m", "must be above trim_alt_min_m")
    for key in (
        "range_m",
        "roll_rate_limit_dps",
        "stall_alpha_deg",
        "l1_period_s",
        "l1_damping",
        "max_climb_mps",
        "max_pitch_deg",
        "max_xtrack_leg_m",
        "max_xtrack_arc_m",
    ):
        if getattr(card, key) <= 0.0:
            raise bad(key, "must be > 0")
    if card.model_dir:
        xml = Path(card.model_dir) / card.model / f"{card.model}.xml"
        if not xml.is_file():
            raise bad("model.dir", f"no JSBSim model {xml}")


@functools.lru_cache(maxsize=64)
def _load(path: str, name: str) -> Airframe:
    p = Path(path)
    return parse_card(p.read_text(encoding="utf-8"), p, name)


def get_airframe(name: str) -> Airframe:
    """The card ``<name>/airframe.toml`` that wins on the search path (cached)."""
    return _load(str(card_path(name)), name)


def resolve_airframe(name: str, overrides: Mapping[str, float] | None = None) -> Airframe:
    """The card with numeric fields overridden (a scenario's ``[airframe]`` table)."""
    card = get_airframe(name)
    if not overrides:
        return card
    values: dict[str, Any] = {}
    for key, value in overrides.items():
        field = _ALIASES.get(key, key)
        if field not in _NUMERIC:
            raise AirframeError(f"airframe.{key}: not an airframe field")
        values[field] = _number(Path("airframe"), key, value) if value is not None else value
    out = dataclasses.replace(card, **values)
    _validate(out, "airframe")
    return out


def airframe_from_record(record: Mapping[str, Any]) -> Airframe:
    """An ``Airframe`` from its ``dataclasses.asdict`` record as JSON gave it back (lists for
    tuples; keys it does not know are left out). A record that no longer fits: ``TypeError``."""
    known = {f.name for f in dataclasses.fields(Airframe)}
    values = {k: v for k, v in record.items() if k in known}
    values["startup"] = tuple((str(p), float(v)) for p, v in values.get("startup", ()))
    values["engines"] = tuple(EngineSetup(**e) for e in values.get("engines", ()))
    if values.get("endurance") is not None:
        values["endurance"] = endurance_from_record(values["endurance"])
    return Airframe(**values)
