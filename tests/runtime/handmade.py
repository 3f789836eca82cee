"""Machines built directly as frozen models, so runtime tests do not depend on the parser."""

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
    Simulation,
    StateVariable,
    Switch,
)


def table_algorithm(
    name: str, table: dict, cost: float = 0.0, p: float = 1.0, prior=None, confidence: float = 0.0
) -> Algorithm:
    return Algorithm(
        name=name,
        cost=cost,
        raw_cost=cost,
        probability=p,
        reliability=table,
        prior=prior,
        confidence=confidence,
    )


def furnace(**learning) -> Machine:
    """Case study 1 as the thesis ran it (Table 7.1)."""
    fuel = StateVariable("fuel", ("methane", "methane_n2"), "methane")
    lrn = Learning(
        forgetting_reliability=0.97,
        forgetting_production=0.98,
        forgetting_algorithm=0.98,
        **learning,
    )
    events = (
        PrimitiveEvent("e1", (table_algorithm("a11", {(): 1.0}),)),
        PrimitiveEvent("e2", (table_algorithm("a21", {(): 1.0}),)),
        PrimitiveEvent(
            "e3",
            (table_algorithm("a31", {("methane",): 0.6, ("methane_n2",): 0.8}),),
            sees=("fuel",),
        ),
        PrimitiveEvent(
            "e4",
            (table_algorithm("a41", {("methane",): 0.7, ("methane_n2",): 0.55}),),
            sees=("fuel",),
        ),
    )
    prods = (
        Production(0, "regular_operation", "S", ("e1", "e2", "e3"), None, 0.5),
        Production(1, "regular_operation", "S", ("e1", "e2", "e4"), None, 0.5),
    )
    return Machine(
        name="furnace",
        description="",
        file="<furnace>",
        environment=Environment((fuel,), (Switch(200, "fuel", "methane_n2"),), (), False),
        events=events,
        commands=(Command("regular_operation", "S", (0, 1)),),
        productions=prods,
        learning=lrn,
        simulation=Simulation(50, 500, 0),
        max_task_length=3,
        max_derivation_steps=1,
    )


def four_algorithms() -> Machine:
    """Section 6.2.3: one event, four algorithms, R = 0.80/0.85/0.90/0.95."""
    rel = (0.80, 0.85, 0.90, 0.95)
    r0 = (0.90, 0.70, 0.75, 0.90)
    w = (2.0, 0.0, 0.0, 20.0)
    algs = tuple(
        table_algorithm(f"a1{i + 1}", {(): r}, p=0.25, prior=r0[i], confidence=w[i])
        for i, r in enumerate(rel)
    )
    base = Learning()
    scen = (
        Scenario("none", learning=base),
        Scenario("priors", learning=Learning(priors=True)),
        Scenario("fu", learning=Learning(acceleration=True)),
        Scenario("both", learning=Learning(priors=True, acceleration=True)),
    )
    return Machine(
        name="four_algorithms",
        description="",
        file="<four>",
        environment=Environment(),
        events=(PrimitiveEvent("e1", algs),),
        commands=(Command("c", "S", (0,)),),
        productions=(Production(0, "c", "S", ("e1",), None, 1.0),),
        learning=base,
        simulation=Simulation(50, 400, 0),
        scenarios=scen,
        max_task_length=1,
        max_derivation_steps=1,
    )


def robot_tables(**learning) -> Machine:
    """The robot grammar (theory.md 7.3) with table-driven algorithms at Table 7.3's values."""
    lights = StateVariable("lights", ("on", "off"), "on")

    def alg(name, r_on, cost, r_off=None, prior=None, w=0.0, p=0.5):
        table = {(): r_on} if r_off is None else {("on",): r_on, ("off",): r_off}
        return table_algorithm(name, table, cost=cost, p=p, prior=prior, confidence=w)

    events = (
        PrimitiveEvent(
            "e1",
            (
                alg("a11", 0.77, 0.5556, prior=0.77, w=10),
                alg("a12", 0.90, 0.4444, prior=0.90, w=10),
            ),
        ),
        PrimitiveEvent(
            "e2",
            (
                alg("a21", 0.80, 0.1852, prior=0.8, w=10, p=0.25),
                alg("a22", 0.80, 0.1407, prior=0.8, w=10, p=0.25),
                alg("a23", 0.50, 0.1556, prior=0.5, w=10, p=0.25),
                alg("a24", 0.50, 0.2222, prior=0.5, w=10, p=0.25),
            ),
        ),
        PrimitiveEvent(
            "e3",
            (
                alg("a31", 0.85, 0.35, r_off=0.70, prior=0.85, w=50),
                alg("a32", 0.93, 0.35, r_off=0.81, prior=0.93, w=50),
            ),
            sees=("lights",),
        ),
        PrimitiveEvent("e4", (alg("a41", 1.0, 0.0, prior=1.0, w=0, p=1.0),)),
        PrimitiveEvent("e5", (alg("a51", 0.75, 0.2963, prior=0.75, w=20, p=1.0),)),
    )
    prods = (
        Production(0, "grab_strut", "S", ("e3",), "A", 0.5),
        Production(1, "grab_strut", "S", (), "A", 0.5),
        Production(2, "grab_strut", "A", ("e4", "e1"), "B", 1.0),
        Production(3, "grab_strut", "B", ("e2",), None, 0.5),
        Production(4, "grab_strut", "B", ("e5",), None, 0.5),
    )
    return Machine(
        name="robot",
        description="",
        file="<robot>",
        environment=Environment((lights,), (), (), False),
        events=events,
        commands=(Command("grab_strut", "S", (0, 1, 2, 3, 4)),),
        productions=prods,
        learning=Learning(**learning),
        simulation=Simulation(50, 150, 0),
        max_task_length=4,
        max_derivation_steps=3,
    )


def two_choices(**learning) -> Machine:
    """One command, S -> e1 [0.5] | S -> (empty) [0.5]; e1 has a1 (cost 0.2), a2 (cost 0.1)."""
    events = (
        PrimitiveEvent(
            "e1",
            (
                table_algorithm("a1", {(): 0.9}, cost=0.2, p=0.5),
                table_algorithm("a2", {(): 0.6}, cost=0.1, p=0.5),
            ),
            outputs=(),
        ),
    )
    prods = (
        Production(0, "go", "S", ("e1",), None, 0.5),
        Production(1, "go", "S", (), None, 0.5),
    )
    return Machine(
        name="two",
        description="",
        file="<two>",
        environment=Environment(),
        events=events,
        commands=(Command("go", "S", (0, 1)),),
        productions=prods,
        learning=Learning(**learning),
        simulation=Simulation(10, 20, 0),
        max_task_length=1,
        max_derivation_steps=1,
    )
