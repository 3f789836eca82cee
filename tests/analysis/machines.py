"""Machines of the thesis's case studies built by hand (table-driven), for the analysis tests."""

from __future__ import annotations

from hgdl.model.machine import (
    Algorithm,
    Command,
    Environment,
    Learning,
    Machine,
    PrimitiveEvent,
    Production,
    Scenario,
    StateVariable,
    Switch,
)


def algorithm(name: str, cost: float, reliability: dict, probability: float, **kw) -> Algorithm:
    return Algorithm(name=name, cost=cost, raw_cost=cost, probability=probability,
                     reliability=reliability, **kw)


def furnace() -> Machine:
    """Case study 1 (Table 7.1): zero costs, fuel switches to methane_n2 at iteration 200."""
    fuel = StateVariable("fuel", ("methane", "methane_n2"), "methane")
    env = Environment(variables=(fuel,), schedule=(Switch(200, "fuel", "methane_n2"),))

    def fixed(name: str, alg: str) -> PrimitiveEvent:
        return PrimitiveEvent(name, (algorithm(alg, 0.0, {(): 1.0}, 1.0),))

    def by_fuel(name: str, alg: str, r0: float, r1: float) -> PrimitiveEvent:
        table = {("methane",): r0, ("methane_n2",): r1}
        return PrimitiveEvent(name, (algorithm(alg, 0.0, table, 1.0),), sees=("fuel",))

    events = (
        fixed("e1", "a11"),
        fixed("e2", "a21"),
        by_fuel("e3", "a31", 0.60, 0.80),
        by_fuel("e4", "a41", 0.70, 0.55),
    )
    productions = (
        Production(0, "regular_operation", "S", ("e1", "e2", "e3"), None, 0.5),
        Production(1, "regular_operation", "S", ("e1", "e2", "e4"), None, 0.5),
    )
    return Machine(
        name="furnace",
        description="glass furnace operations management",
        file="furnace.hgd",
        environment=env,
        events=events,
        commands=(Command("regular_operation", "S", (0, 1)),),
        productions=productions,
    )


#: True reliabilities used for the robot tests (lights on, lights off), close to theory.md 8.
ROBOT_R = {
    "a11": (0.70, 0.70), "a12": (0.95, 0.95),
    "a21": (0.90, 0.90), "a22": (0.92, 0.92), "a23": (0.60, 0.60), "a24": (0.55, 0.55),
    "a31": (0.82, 0.70), "a32": (0.97, 0.81),
    "a41": (1.00, 1.00), "a51": (0.75, 0.75),
}
ROBOT_C = {
    "a11": 0.5556, "a12": 0.4444, "a21": 0.1852, "a22": 0.1407, "a23": 0.1556, "a24": 0.2222,
    "a31": 0.35, "a32": 0.35, "a41": 0.0, "a51": 0.2963,
}


def robot(reinforcement: str = "indirect") -> Machine:
    """Case study 2 with the grammar of theory.md 7.3 and table-driven reliabilities."""
    lights = StateVariable("lights", ("on", "off"), "on")
    env = Environment(variables=(lights,), schedule=(Switch(150, "lights", "off"),))

    def event(name: str, algs: list[str], sees: tuple[str, ...] = ()) -> PrimitiveEvent:
        out = []
        for a in algs:
            on, off = ROBOT_R[a]
            table = {("on",): on, ("off",): off} if sees else {(): on}
            out.append(algorithm(a, ROBOT_C[a], table, 1.0 / len(algs)))
        return PrimitiveEvent(name, tuple(out), sees=sees)

    events = (
        event("e1", ["a11", "a12"]),
        event("e2", ["a21", "a22", "a23", "a24"]),
        event("e3", ["a31", "a32"], ("lights",)),
        event("e4", ["a41"]),
        event("e5", ["a51"]),
    )
    productions = (
        Production(0, "grab_strut", "S", ("e3",), "A", 0.5),
        Production(1, "grab_strut", "S", (), "A", 0.5),
        Production(2, "grab_strut", "A", ("e4", "e1"), "B", 1.0),
        Production(3, "grab_strut", "B", ("e2",), None, 0.5),
        Production(4, "grab_strut", "B", ("e5",), None, 0.5),
    )
    return Machine(
        name="robot",
        description="PUMA 560 grabs a strut",
        file="robot.hgd",
        environment=env,
        events=events,
        commands=(Command("grab_strut", "S", (0, 1, 2, 3, 4)),),
        productions=productions,
        learning=Learning(reinforcement=reinforcement),  # type: ignore[arg-type]
        scenarios=(
            Scenario("direct", learning=Learning(reinforcement="direct")),
            Scenario("dark", initial={"lights": "off"}, schedule=()),
        ),
    )
