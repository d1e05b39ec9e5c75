"""Scenario files: TOML → frozen ``Scenario`` records (``model``), with strict validation.

Every problem is a ``ScenarioError`` that names the file and the key path
(``error: x.toml: vehicle[1].target: no target "t9"``; array indices are 0-based). Positions are
``[east, north]`` metres in the scenario's local frame around ``[origin]``; headings are degrees
true (CW from north). The loader (``load_scenario`` / ``parse_scenario``) is strict: unknown keys
at any level, wrong types or shapes, non-finite numbers, duplicate ids, dangling references and
out-of-range values are all refused, each with the key path of the first offending value.
Integers are accepted where floats are expected; booleans are never numbers.
"""

from __future__ import annotations

import dataclasses
import difflib
import math
import os
import tomllib
from collections.abc import Callable, Mapping
from typing import Any, TypeVar, cast

from ..errors import InputError
from ..geometry import Vec2
from ..verdict import CHECK_NAMES, MISSION_ID
from .model import (
    FOLLOW_MODES,
    ID_RULE,
    MIN_TRACE_HZ,
    THREAT_MODELS,
    TURBULENCE_LEVELS,
    Expect,
    FollowMode,
    Mission,
    Origin,
    PlannerSettings,
    Popup,
    Radar,
    Sam,
    Scenario,
    SimSettings,
    Target,
    ThreatModel,
    Turbulence,
    Vehicle,
    Wind,
    is_safe_id,
)

# Two vehicles starting closer than this (in 3-D) would start in collision: refused.
MIN_START_GAP_M = 50.0
MIN_TURN_STEP_DEG = 0.1  # the paper's θmax per turning step is about 10°


class ScenarioError(InputError):
    """Bad scenario input. ``str(err)`` is the one line the CLI prints after ``error: ``."""

    def __init__(self, path: str, key: str, message: str) -> None:
        self.path, self.key, self.message = path, key, message
        where = f"{path}: {key}" if key else path
        super().__init__(f"{where}: {message}")


# fmt: off
_TOP_KEYS = (
    "name", "description", "origin", "planner", "sam", "radar", "vehicle", "target", "mission",
    "wind", "popup", "sim", "expect", "airframe"
)
_SITE_KEYS = ("id", "position_m", "range_m")
_VEHICLE_KEYS = (
    "id", "position_m", "heading_deg", "altitude_m", "airframe", "target", "turn_rate_limit_dps"
)
# fmt: on

_MISSING: Any = object()
_T = TypeVar("_T")


def load_scenario(path: str | os.PathLike[str]) -> Scenario:
    """Read and validate a scenario file; raise ``ScenarioError`` naming the file and key."""
    label = os.fspath(path)
    try:
        with open(label, "rb") as fh:
            raw = fh.read()
    except FileNotFoundError:
        raise ScenarioError(label, "", "no such file") from None
    except OSError as exc:
        raise ScenarioError(label, "", f"cannot read ({exc.strerror})") from None
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError:
        raise ScenarioError(label, "", "not TOML (not UTF-8 text)") from None
    return parse_scenario(text, label)


def parse_scenario(text: str, path: str = "<string>") -> Scenario:
    """Validate TOML ``text`` as a scenario; ``path`` is only used in error messages."""
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ScenarioError(path, "", f"not TOML ({exc})") from None
    return _Reader(path).scenario(data)


def _join(where: str, key: str) -> str:
    return f"{where}.{key}" if where else key


class _Reader:
    """Reads one parsed TOML document; every method raises ``ScenarioError`` with a key path."""

    def __init__(self, path: str) -> None:
        self.path = path

    def err(self, key: str, message: str) -> ScenarioError:
        return ScenarioError(self.path, key, message)

    # --- shapes and scalar types -------------------------------------------------------------
    def keys(self, d: Mapping[str, Any], where: str, allowed: tuple[str, ...]) -> None:
        for key in d:
            if key not in allowed:
                near = difflib.get_close_matches(key, allowed, n=1)
                hint = f' (did you mean "{near[0]}"?)' if near else ""
                raise self.err(_join(where, key), f"unknown key{hint}")

    def table(self, d: Mapping[str, Any], key: str, where: str = "") -> dict[str, Any]:
        value = d.get(key, {})
        if not isinstance(value, dict):
            raise self.err(_join(where, key), f"must be a table ([{key}])")
        return value

    def array(self, d: Mapping[str, Any], key: str) -> list[dict[str, Any]]:
        value = d.get(key, [])
        if not isinstance(value, list) or not all(isinstance(v, dict) for v in value):
            raise self.err(key, f"must be an array of tables ([[{key}]])")
        return value

    def get(
        self,
        d: Mapping[str, Any],
        where: str,
        key: str,
        default: Any,
        convert: Callable[[Any, str], _T],
    ) -> _T:
        if key not in d:
            if default is _MISSING:
                raise self.err(_join(where, key), "missing")
            return cast(_T, default)
        return convert(d[key], _join(where, key))

    def as_float(self, value: Any, key: str) -> float:
        if isinstance(value, bool) or not isinstance(value, int | float):
            raise self.err(key, "must be a number")
        if not math.isfinite(value):
            raise self.err(key, "must be finite")
        return float(value)

    def as_int(self, value: Any, key: str) -> int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise self.err(key, "must be an integer")
        return value

    def as_bool(self, value: Any, key: str) -> bool:
        if not isinstance(value, bool):
            raise self.err(key, "must be true or false")
        return value

    def as_str(self, value: Any, key: str) -> str:
        if not isinstance(value, str):
            raise self.err(key, "must be a string")
        return value

    def as_id(self, value: Any, key: str) -> str:
        s = self.as_str(value, key)
        if not s.strip():
            raise self.err(key, "must not be empty")
        return s

    def as_safe_id(self, value: Any, key: str) -> str:
        """An id: it names topics, entity paths and files, so only ``ID_RULE`` characters."""
        s = self.as_id(value, key)
        if not is_safe_id(s):
            shown = s if len(s) <= 40 else s[:37] + "..."
            raise self.err(key, f"{shown!r} is not an id: {ID_RULE}")
        return s

    def as_vec2(self, value: Any, key: str) -> Vec2:
        if not isinstance(value, list) or len(value) != 2:
            raise self.err(key, "must be [east, north]: two numbers")
        return (self.as_float(value[0], f"{key}[0]"), self.as_float(value[1], f"{key}[1]"))

    def choice(self, options: tuple[str, ...]) -> Callable[[Any, str], str]:
        def convert(value: Any, key: str) -> str:
            s = self.as_str(value, key)
            if s not in options:
                raise self.err(key, f'must be one of {", ".join(options)} (got "{s}")')
            return s

        return convert

    def positive(self, value: float, key: str, *, allow_zero: bool = False) -> float:
        if value < 0 or (value == 0 and not allow_zero):
            raise self.err(key, "must be >= 0" if allow_zero else "must be > 0")
        return value

    # --- tables --------------------------------------------------------------------------
    def scenario(self, data: dict[str, Any]) -> Scenario:
        self.keys(data, "", _TOP_KEYS)
        name = self.get(data, "", "name", _MISSING, self.as_id)
        description = self.get(data, "", "description", "", self.as_str)
        origin = self.origin(self.table(data, "origin"))
        planner = self.planner(self.table(data, "planner"))
        sams = tuple(self.sam(d, f"sam[{i}]") for i, d in enumerate(self.array(data, "sam")))
        radars = tuple(
            self.radar(d, f"radar[{i}]") for i, d in enumerate(self.array(data, "radar"))
        )
        vehicles = tuple(
            self.vehicle(d, f"vehicle[{i}]") for i, d in enumerate(self.array(data, "vehicle"))
        )
        targets = tuple(
            self.target(d, f"target[{i}]") for i, d in enumerate(self.array(data, "target"))
        )
        popups = tuple(
            self.popup(d, f"popup[{i}]") for i, d in enumerate(self.array(data, "popup"))
        )
        if not vehicles:
            raise self.err("vehicle", "at least one [[vehicle]] is required")
        if not targets:
            raise self.err("target", "at least one [[target]] is required")
        mission = self.mission(self.table(data, "mission"), n_vehicles=len(vehicles))
        wind = self.wind(self.table(data, "wind"))
        sim = self.sim(self.table(data, "sim"))
        expect = self.expect(self.table(data, "expect"))
        overrides = self.airframe_overrides(self.table(data, "airframe"))

        self.unique([("sam", s.id) for s in sams] + [("popup", p.id) for p in popups])
        self.unique([("radar", r.id) for r in radars])
        self.unique([("vehicle", v.id) for v in vehicles])
        for i, v in enumerate(vehicles):
            if v.id == MISSION_ID:
                raise self.err(
                    f"vehicle[{i}].id", f'"{MISSION_ID}" is reserved (mission-level checks use it)'
                )
        self.unique([("target", t.id) for t in targets])
        target_ids = {t.id for t in targets}
        for i, v in enumerate(vehicles):
            if v.target is not None and v.target not in target_ids:
                raise self.err(f"vehicle[{i}].target", f'no target "{v.target}"')
        self.airframes(vehicles, overrides, mission=mission)
        points = [(f"vehicle[{i}].position_m", v.position_m) for i, v in enumerate(vehicles)]
        points += [(f"target[{i}].position_m", t.position_m) for i, t in enumerate(targets)]
        for key, pos in points:
            self.outside_safe_circles(pos, key, sams, planner.safety_margin)
        self.starts_apart(vehicles)
        self.targets_away_from_starts(vehicles, targets, mission.capture_radius_m)
        return Scenario(
            name=name,
            description=description,
            origin=origin,
            planner=planner,
            sams=sams,
            radars=radars,
            vehicles=vehicles,
            targets=targets,
            mission=mission,
            wind=wind,
            popups=popups,
            sim=sim,
            expect=expect,
            airframe_overrides=overrides,
            source_path=self.path,
        )

    def origin(self, d: dict[str, Any]) -> Origin:
        self.keys(d, "origin", ("lat_deg", "lon_deg", "alt_m"))
        lat = self.get(d, "origin", "lat_deg", 0.0, self.as_float)
        lon = self.get(d, "origin", "lon_deg", 0.0, self.as_float)
        alt = self.get(d, "origin", "alt_m", 0.0, self.as_float)
        if not -90.0 <= lat <= 90.0:
            raise self.err("origin.lat_deg", "must be within -90..90")
        if not -180.0 <= lon <= 180.0:
            raise self.err("origin.lon_deg", "must be within -180..180")
        return Origin(lat_deg=lat, lon_deg=lon, alt_m=alt)

    def planner(self, d: dict[str, Any]) -> PlannerSettings:
        w = "planner"
        self.keys(d, w, ("threat_weight", "safety_margin", "turn_step_deg", "threat_model"))
        dflt = PlannerSettings()
        k = self.get(d, w, "threat_weight", dflt.threat_weight, self.as_float)
        if not 0.0 <= k <= 1.0:
            raise self.err("planner.threat_weight", "must be within 0..1")
        margin = self.get(d, w, "safety_margin", dflt.safety_margin, self.as_float)
        self.positive(margin, "planner.safety_margin", allow_zero=True)
        step = self.get(d, w, "turn_step_deg", dflt.turn_step_deg, self.as_float)
        if not MIN_TURN_STEP_DEG <= step <= 180.0:  # (finer steps: millions of waypoints)
            raise self.err("planner.turn_step_deg", f"must be within [{MIN_TURN_STEP_DEG:g}, 180]")
        model = self.get(d, w, "threat_model", dflt.threat_model, self.choice(THREAT_MODELS))
        return PlannerSettings(
            threat_weight=k,
            safety_margin=margin,
            turn_step_deg=step,
            threat_model=cast(ThreatModel, model),
        )

    def site(
        self, d: dict[str, Any], w: str, extra: tuple[str, ...] = ()
    ) -> tuple[str, Vec2, float]:
        self.keys(d, w, _SITE_KEYS + extra)
        sid = self.get(d, w, "id", _MISSING, self.as_safe_id)
        pos = self.get(d, w, "position_m", _MISSING, self.as_vec2)
        rng = self.positive(self.get(d, w, "range_m", _MISSING, self.as_float), f"{w}.range_m")
        return sid, pos, rng

    def sam(self, d: dict[str, Any], w: str) -> Sam:
        sid, pos, rng = self.site(d, w)
        return Sam(id=sid, position_m=pos, range_m=rng)

    def radar(self, d: dict[str, Any], w: str) -> Radar:
        sid, pos, rng = self.site(d, w)
        return Radar(id=sid, position_m=pos, range_m=rng)

    def popup(self, d: dict[str, Any], w: str) -> Popup:
        sid, pos, rng = self.site(d, w, ("t_s",))
        t_s = self.get(d, w, "t_s", _MISSING, self.as_float)
        self.positive(t_s, f"{w}.t_s", allow_zero=True)
        return Popup(id=sid, position_m=pos, range_m=rng, t_s=t_s)

    def vehicle(self, d: dict[str, Any], w: str) -> Vehicle:
        self.keys(d, w, _VEHICLE_KEYS)
        dflt = Vehicle(id="", position_m=(0.0, 0.0))
        trl = self.get(d, w, "turn_rate_limit_dps", None, self.as_float)
        if trl is not None:
            self.positive(trl, f"{w}.turn_rate_limit_dps")
        return Vehicle(
            id=self.get(d, w, "id", _MISSING, self.as_safe_id),
            position_m=self.get(d, w, "position_m", _MISSING, self.as_vec2),
            heading_deg=self.get(d, w, "heading_deg", None, self.as_float),
            altitude_m=self.positive(
                self.get(d, w, "altitude_m", dflt.altitude_m, self.as_float), f"{w}.altitude_m"
            ),
            airframe=self.get(d, w, "airframe", dflt.airframe, self.as_safe_id),
            target=self.get(d, w, "target", None, self.as_safe_id),
            turn_rate_limit_dps=trl,
        )

    def target(self, d: dict[str, Any], w: str) -> Target:
        self.keys(d, w, ("id", "position_m"))
        return Target(
            id=self.get(d, w, "id", _MISSING, self.as_safe_id),
            position_m=self.get(d, w, "position_m", _MISSING, self.as_vec2),
        )

    def mission(self, d: dict[str, Any], *, n_vehicles: int) -> Mission:
        w = "mission"
        keys: tuple[str, ...] = ("rendezvous", "arrival_tolerance_s", "capture_radius_m")
        keys += ("speed_reserve_mps", "speed_reserve_share")
        keys += ("min_separation_m", "min_vertical_separation_m", "deconflict")
        keys += ("fuel_reserve_share",)
        self.keys(d, w, keys)
        dflt = Mission()
        tol = self.get(d, w, "arrival_tolerance_s", dflt.arrival_tolerance_s, self.as_float)
        cap = self.get(d, w, "capture_radius_m", dflt.capture_radius_m, self.as_float)
        reserve = self.get(d, w, "speed_reserve_mps", None, self.as_float)
        share = self.get(d, w, "speed_reserve_share", None, self.as_float)
        if reserve is not None and share is not None:
            raise self.err(
                "mission.speed_reserve_share",
                "give speed_reserve_mps (m/s, every vehicle) or speed_reserve_share, not both",
            )
        if share is not None and not 0.0 <= share < 1.0:
            raise self.err("mission.speed_reserve_share", "must be within [0, 1)")
        fuel = self.get(d, w, "fuel_reserve_share", None, self.as_float)
        if fuel is not None and not 0.0 <= fuel < 1.0:
            raise self.err("mission.fuel_reserve_share", "must be within [0, 1)")
        sep = self.get(d, w, "min_separation_m", dflt.min_separation_m, self.as_float)
        vsep = self.get(
            d, w, "min_vertical_separation_m", dflt.min_vertical_separation_m, self.as_float
        )
        return Mission(
            rendezvous=self.get(d, w, "rendezvous", n_vehicles > 1, self.as_bool),
            arrival_tolerance_s=self.positive(tol, "mission.arrival_tolerance_s"),
            capture_radius_m=self.positive(cap, "mission.capture_radius_m"),
            speed_reserve_mps=None
            if reserve is None
            else self.positive(reserve, "mission.speed_reserve_mps", allow_zero=True),
            speed_reserve_share=share,
            min_separation_m=self.positive(sep, "mission.min_separation_m"),
            min_vertical_separation_m=self.positive(vsep, "mission.min_vertical_separation_m"),
            deconflict=self.get(d, w, "deconflict", dflt.deconflict, self.as_bool),
            fuel_reserve_share=fuel,
        )

    def wind(self, d: dict[str, Any]) -> Wind:
        w = "wind"
        self.keys(d, w, ("speed_mps", "from_deg", "turbulence", "seed"))
        speed = self.get(d, w, "speed_mps", 0.0, self.as_float)
        seed = self.get(d, w, "seed", 0, self.as_int)
        if seed < 0:
            raise self.err("wind.seed", "must be >= 0")
        return Wind(
            speed_mps=self.positive(speed, "wind.speed_mps", allow_zero=True),
            from_deg=self.get(d, w, "from_deg", 0.0, self.as_float),
            turbulence=cast(
                Turbulence, self.get(d, w, "turbulence", "none", self.choice(TURBULENCE_LEVELS))
            ),
            seed=seed,
        )

    def sim(self, d: dict[str, Any]) -> SimSettings:
        w = "sim"
        self.keys(d, w, ("dt_s", "follow", "limit_turn_rate", "control_hz", "trace_hz", "seed"))
        dflt = SimSettings()
        dt = self.get(d, w, "dt_s", dflt.dt_s, self.as_float)
        if not 0.0 < dt <= 0.1:
            raise self.err("sim.dt_s", "must be within (0, 0.1]")
        control_hz = self.get(d, w, "control_hz", dflt.control_hz, self.as_float)
        trace_hz = self.get(d, w, "trace_hz", dflt.trace_hz, self.as_float)
        if trace_hz < MIN_TRACE_HZ:
            raise self.err("sim.trace_hz", f"must be >= {MIN_TRACE_HZ:g}")
        for key, hz in (("control_hz", control_hz), ("trace_hz", trace_hz)):
            self.positive(hz, f"sim.{key}")
            steps = 1.0 / (hz * dt)
            if steps < 1.0 - 1e-9 or abs(steps - round(steps)) > 1e-6 * max(1.0, steps):
                raise self.err(
                    f"sim.{key}",
                    f"must divide the simulation rate 1/dt_s = {1.0 / dt:g} Hz "
                    f"(1/({key}·dt_s) = {steps:g} steps is not a whole number >= 1)",
                )
        seed = self.get(d, w, "seed", dflt.seed, self.as_int)
        if seed < 0:
            raise self.err("sim.seed", "must be >= 0")
        return SimSettings(
            dt_s=dt,
            follow=cast(
                FollowMode, self.get(d, w, "follow", dflt.follow, self.choice(FOLLOW_MODES))
            ),
            limit_turn_rate=self.get(d, w, "limit_turn_rate", dflt.limit_turn_rate, self.as_bool),
            control_hz=control_hz,
            trace_hz=trace_hz,
            seed=seed,
        )

    def expect(self, d: dict[str, Any]) -> Expect:
        self.keys(d, "expect", ("passed", "failing"))
        failing: list[str] = []
        raw = d.get("failing", [])
        if not isinstance(raw, list):
            raise self.err("expect.failing", "must be an array of check names")
        for i, name in enumerate(raw):
            key = f"expect.failing[{i}]"
            if self.choice(CHECK_NAMES)(name, key) in failing:
                raise self.err(key, f'"{name}" is listed twice')
            failing.append(name)
        passed = self.get(d, "expect", "passed", not failing, self.as_bool)
        if passed and failing:
            raise self.err("expect.failing", "must be empty when expect.passed = true")
        return Expect(passed=passed, failing=tuple(failing))

    def airframe_overrides(self, d: dict[str, Any]) -> tuple[tuple[str, float], ...]:
        allowed = _airframe_numeric_fields()
        self.keys(d, "airframe", allowed)
        return tuple((k, self.as_float(v, f"airframe.{k}")) for k, v in d.items())

    # --- cross-references ----------------------------------------------------------------
    def unique(self, items: list[tuple[str, str]]) -> None:
        seen: dict[str, str] = {}
        counters: dict[str, int] = {}
        for kind, item_id in items:
            i = counters.get(kind, 0)
            counters[kind] = i + 1
            here = f"{kind}[{i}]"
            if item_id in seen:
                raise self.err(f"{here}.id", f'duplicate id "{item_id}" (also {seen[item_id]})')
            seen[item_id] = here

    def airframes(
        self,
        vehicles: tuple[Vehicle, ...],
        overrides: tuple[tuple[str, float], ...],
        *,
        mission: Mission,
    ) -> None:
        from .. import airframe as af  # the airframe module owns card lookup and validation

        for i, v in enumerate(vehicles):
            try:
                card = af.get_airframe(v.airframe)
            except af.AirframeError as exc:
                raise self.err(f"vehicle[{i}].airframe", str(exc)) from None
            if not overrides:
                self.reserve_fits(card, i, mission)
                continue
            try:
                card = af.resolve_airframe(v.airframe, dict(overrides))
            except (af.AirframeError, TypeError, ValueError) as exc:
                raise self.err(*_override_error(str(exc).splitlines()[0])) from None
            if not 0.0 < card.min_speed_mps <= card.cruise_mps <= card.max_speed_mps:
                raise self.err("airframe", "needs 0 < min_speed_mps <= cruise_mps <= max_speed_mps")
            if not 0.0 < card.max_bank_deg < 90.0:
                raise self.err("airframe.max_bank_deg", "must be within (0, 90)")
            if card.range_m <= 0.0:
                raise self.err("airframe.range_m", "must be > 0")
            self.reserve_fits(card, i, mission)

    def reserve_fits(self, card: Any, i: int, mission: Mission) -> None:
        """The speed reserve leaves a planning top speed above the vehicle's minimum speed (a
        share below 1 of the band always does)."""
        span = card.max_speed_mps - card.min_speed_mps
        if mission.speed_reserve_mps is not None and mission.speed_reserve_mps >= span:
            raise self.err(
                "mission.speed_reserve_mps",
                f"must be below the speed range of vehicle[{i}] ({card.name}: "
                f"{card.min_speed_mps:g}..{card.max_speed_mps:g} m/s)",
            )

    def starts_apart(self, vehicles: tuple[Vehicle, ...]) -> None:
        """No two vehicles start in one place (closer than ``MIN_START_GAP_M`` in 3-D)."""
        for j, b in enumerate(vehicles):
            for i, a in enumerate(vehicles[:j]):
                dx, dy = b.position_m[0] - a.position_m[0], b.position_m[1] - a.position_m[1]
                d = math.sqrt(dx * dx + dy * dy + (b.altitude_m - a.altitude_m) ** 2)
                if d < MIN_START_GAP_M:
                    raise self.err(
                        f"vehicle[{j}].position_m",
                        f'{d:.0f} m from the start of vehicle "{a.id}" (vehicle[{i}]): two '
                        f"vehicles cannot start within {MIN_START_GAP_M:g} m of each other",
                    )

    def targets_away_from_starts(
        self, vehicles: tuple[Vehicle, ...], targets: tuple[Target, ...], capture_m: float
    ) -> None:
        """No target lies within the capture radius of a start: that flight would be over
        before it began (and would prove nothing)."""
        for j, t in enumerate(targets):
            for i, v in enumerate(vehicles):
                d = math.hypot(t.position_m[0] - v.position_m[0], t.position_m[1] - v.position_m[1])
                if d < capture_m:
                    raise self.err(
                        f"target[{j}].position_m",
                        f'{d:.0f} m from the start of vehicle "{v.id}" (vehicle[{i}]), within '
                        f"the capture radius {capture_m:g} m: it would arrive without flying",
                    )

    def outside_safe_circles(
        self, pos: Vec2, key: str, sams: tuple[Sam, ...], margin: float
    ) -> None:
        for sam in sams:
            r = sam.safe_radius_m(margin)
            d = math.hypot(pos[0] - sam.position_m[0], pos[1] - sam.position_m[1])
            if d < r:
                raise self.err(
                    key,
                    f'inside the safe circle of sam "{sam.id}" '
                    f"({d:.0f} m from its centre, radius {r:.0f} m)",
                )


def _airframe_numeric_fields() -> tuple[str, ...]:
    """The ``Airframe`` fields an ``[airframe]`` table may override: the numeric ones."""
    from ..airframe import Airframe

    names = []
    for f in dataclasses.fields(Airframe):
        kind = str(f.type)
        if f.name != "name" and ("float" in kind or "int" in kind) and "str" not in kind:
            names.append(f.name)
    return tuple(names)


def _override_error(text: str) -> tuple[str, str]:
    """Key path and message for an airframe error about an override.

    The airframe module names the card and the card key (``airframe: limits.max_bank_deg:
    must be …``); the scenario key is ``airframe.<field>``.
    """
    parts = text.split(": ", 2)
    if len(parts) == 3 and parts[0] == "airframe":
        return f"airframe.{parts[1].rsplit('.', 1)[-1]}", parts[2]
    if len(parts) >= 2 and parts[0].startswith("airframe."):
        return parts[0], ": ".join(parts[1:])
    return "airframe", text
