"""What a flight has to fly on: the model's fuel tanks (and the engines each feeds) or its battery.

JSBSim draws an engine's fuel from the tanks its ``<feed>`` elements list and starves the engine
once none of them (selected, priority > 0) holds more than its unusable fuel
(``FGPropulsion::ConsumeFuel``). The feeds are no properties, so ``model_feeds`` reads them from
the model's XML. A battery is a model's own system (``systems/battery/…``, ours: the
Aerosonde's): its energy left ≤ 0 is an empty battery. ``Store`` reads either in SI — kg of
fuel, J of battery —: ``left()``, what the flight may still use, and ``empty()``, why it can use
no more (None while it can). With engines on separate tanks (the T38's two) the fuel left is
what lasts until the first engine starves, the engines burning alike: N·min over the groups of
engines that share tanks of the group's fuel per engine.
"""

from __future__ import annotations

import functools
import xml.etree.ElementTree as ET
from collections.abc import Callable
from pathlib import Path

from ..airframe import Airframe
from ..endurance import BATTERY, FUEL
from . import jsbsim_props as jp


@functools.lru_cache(maxsize=32)
def model_feeds(model: str, model_dir: str | None) -> tuple[tuple[int, ...], ...] | None:
    """Per engine, in the model's order, the tanks it draws from (its ``<feed>`` elements);
    None when the XML cannot be read or an engine lists none (then every tank feeds it)."""
    if model_dir:
        xml = Path(model_dir) / model / f"{model}.xml"
    else:
        import jsbsim

        xml = Path(jsbsim.get_default_root_dir()) / "aircraft" / model / f"{model}.xml"
    try:
        propulsion = ET.parse(xml).getroot().find("propulsion")
    except (OSError, ET.ParseError):
        return None
    if propulsion is None:
        return None
    feeds = []
    for engine in propulsion.findall("engine"):
        tanks = tuple(int(f.text.strip()) for f in engine.findall("feed") if f.text)
        if not tanks:
            return None
        feeds.append(tanks)
    return tuple(feeds)


def tank_count(props: jp.Properties) -> int:
    n = 0
    while n < jp.MAX_TANKS and props.has(jp.tank_prop("contents", n)):
        n += 1
    return n


class Store:
    """A flight's fuel (kg) or battery energy (J), read through cached property nodes."""

    def __init__(self, props: jp.Properties, kind: str, feeds: tuple[tuple[int, ...], ...]):
        self.kind = kind
        self._left_j: Callable[[], float] | None = None
        self._contents: list[tuple[Callable[[], float], float]] = []
        self._unusable_kg: list[float] = []
        self.feeds: tuple[tuple[int, ...], ...] = ()
        self.groups: tuple[tuple[tuple[int, ...], tuple[int, ...]], ...] = ()
        if kind == BATTERY:
            get, k = props.raw_getter(jp.BATTERY_LEFT_J)
            self._left_j = lambda: get() * k
            return
        n = tank_count(props)
        self._contents = [props.raw_getter(jp.tank_prop("contents", i)) for i in range(n)]
        self._unusable_kg = [
            props.get(jp.tank_prop("unusable", i)) * props.get(jp.tank_prop("density", i))
            for i in range(n)
        ]
        selected = {i for i in range(n) if props.get(jp.tank_prop("priority", i)) > 0.0}
        self.feeds = tuple(tuple(t for t in f if t in selected) for f in feeds)
        self.groups = _groups(self.feeds)

    def tank_fuel_kg(self) -> list[float]:
        """Each tank's usable fuel (contents less unusable, ≥ 0)."""
        pairs = zip(self._contents, self._unusable_kg, strict=True)
        return [max(0.0, get() * k - u) for (get, k), u in pairs]

    def total(self) -> float:
        """Every tank's usable fuel together (kg), or the battery's energy left (J): what the
        model's use per second is measured on."""
        if self._left_j is not None:
            return max(0.0, self._left_j())
        return sum(self.tank_fuel_kg())

    def left(self) -> float:
        """What the flight may still use: kg of fuel until the first engine starves, or J."""
        if self._left_j is not None:
            return max(0.0, self._left_j())
        fuel = self.tank_fuel_kg()
        n = sum(len(engines) for engines, _ in self.groups)
        return n * min(sum(fuel[t] for t in tanks) / len(engines) for engines, tanks in self.groups)

    def empty(self) -> str | None:
        """Why the store can give no more (an engine starved, the battery spent), else None."""
        if self._left_j is not None:
            return "the battery's usable energy is spent" if self._left_j() <= 0.0 else None
        fuel = self.tank_fuel_kg()
        for i, tanks in enumerate(self.feeds):
            if all(fuel[t] <= 0.0 for t in tanks):
                names = ", ".join(str(t) for t in tanks) or "none selected"
                return f"engine {i} starved (its tanks {names} hold no usable fuel)"
        return None


def _groups(
    feeds: tuple[tuple[int, ...], ...],
) -> tuple[tuple[tuple[int, ...], tuple[int, ...]], ...]:
    """(engines, tanks) of each group of engines that share tanks, in engine order."""
    groups: list[tuple[set[int], set[int]]] = []
    for engine, tanks in enumerate(feeds):
        mine = ({engine}, set(tanks))
        for g in [g for g in groups if g[1] & mine[1]]:
            groups.remove(g)
            mine = (mine[0] | g[0], mine[1] | g[1])
        groups.append(mine)
    groups.sort(key=lambda g: min(g[0]))
    return tuple((tuple(sorted(e)), tuple(sorted(t))) for e, t in groups)


def open_store(props: jp.Properties, airframe: Airframe, n_engines: int) -> Store | None:
    """The model's store: its battery when it has one, else its fuel tanks; None with neither
    (a model that flies on nothing the testbed can gauge)."""
    if props.has(jp.BATTERY_LEFT_J):
        return Store(props, BATTERY, ())
    n_tanks = tank_count(props)
    if n_tanks == 0 or n_engines == 0:
        return None
    feeds = model_feeds(airframe.model, airframe.model_path)
    if feeds is None or len(feeds) != n_engines:
        feeds = tuple(tuple(range(n_tanks)) for _ in range(n_engines))
    feeds = tuple(tuple(t for t in f if 0 <= t < n_tanks) for f in feeds)
    return Store(props, FUEL, feeds)
