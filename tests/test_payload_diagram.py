"""The KR5's load diagram: a payload with the wrist's own links 4-6 must stay within joints 4-6's drive
limits, statically (their weight) and dynamically (their inertia times the reference accelerations),
in the worst wrist pose; a load beyond it is refused before the run, naming the limit."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from kr5sim import InputError, run
from kr5sim.kinematics import FLANGE_IN_FRAME6, read_model_facts
from kr5sim.sim import Plant, make_payload
from kr5sim.sim.payload import GRAVITY, REFERENCE_ACCEL, load_limit_mm, wrist_moments

LIMITS = Plant().force_limit


def test_a_5_kg_load_beyond_the_load_diagram_is_refused_before_the_run_naming_the_limit() -> None:
    """5 kg 284 mm out of the flange (CM {Z 284}) alone loads joint 5 just under its 19.6 N m, but with
    the wrist's own weight over it: refused by the plant and by `run`, naming joint 5 and the limit."""
    load = make_payload(5.0, [0.0, 0.0, 284.0])
    alone = GRAVITY * 5.0 * (FLANGE_IN_FRAME6[2, 3] + 0.284)
    assert alone < LIMITS[4] < wrist_moments(load)["static"][1]  # the old check accepted it
    message = r"static moment on joint 5 reaches 20\.5 N m, over the drive's limit of 19\.6 N m \(1\.05x\)"
    with pytest.raises(InputError, match=message) as err:
        Plant(payload=load)
    assert err.value.arg == "payload" and "CM {X 0, Y 0, Z 284} mm" in err.value.message
    assert "at most 161 mm" in err.value.message  # what to do: where a 5 kg load may be
    with pytest.raises(InputError, match="outside the KR5's load diagram"):
        run("line", payload=load)


def test_the_wrist_adds_its_own_weight_and_inertia() -> None:
    """With no load, joints 4 and 5 carry link 6's weight (1 kg, 95 mm from the wrist centre) and the
    links' inertia; the static moment with a load is the sum of the wrist's and the load's."""
    facts = read_model_facts()
    wrist = wrist_moments(None)
    assert wrist["static"] == pytest.approx([GRAVITY * facts.link_masses[5] * 0.095] * 2 + [0.0], abs=1e-9)
    assert (wrist["inertia"] > 0).all() and wrist["inertia"][0] > wrist["inertia"][1] > wrist["inertia"][2]
    load = make_payload(2.0, [0.0, 0.0, 50.0])
    static = wrist_moments(load)["static"]
    assert static[1] == pytest.approx(wrist["static"][1] + GRAVITY * 2.0 * 0.165, rel=1e-9)
    assert wrist_moments(load)["dynamic"] == pytest.approx(wrist_moments(load)["inertia"] * REFERENCE_ACCEL)


@pytest.mark.parametrize(
    ("mass", "com", "inertia"),
    [
        (5.0, [0.0, 0.0, 0.0], None),  # the rated load at the flange
        (5.0, [0.0, 0.0, 100.0], [0.012, 0.012, 0.01]),  # the docs' 5 kg, 100 mm out (guide/simulation.md)
        (3.5, [-40.0, 0.0, 150.0], [0.03, 0.03, 0.01]),  # examples/arc_weld.toml's torch
        (2.0, [100.0, 0.0, 50.0], None),
    ],
)
def test_loads_inside_the_diagram_are_accepted(
    mass: float, com: list[float], inertia: list[float] | None
) -> None:
    """Loads within every wrist limit compile into the plant."""
    load = make_payload(mass, com, inertia)
    moments = wrist_moments(load)
    assert (moments["static"] < LIMITS[3:]).all() and (moments["dynamic"] < LIMITS[3:]).all()
    assert Plant(payload=load).payload == load


def test_the_diagrams_edge_is_where_a_limit_is_reached() -> None:
    """At 5 kg the centre of mass may be 161 mm out of the flange (joint 5's dynamic moment); 2 mm
    further is refused naming it; sideways (flange x) the edge is joint 6's."""
    edge = load_limit_mm(make_payload(5.0, [0.0, 0.0, 1.0]), LIMITS)
    assert 150.0 < edge < 170.0
    Plant(payload=make_payload(5.0, [0.0, 0.0, edge - 1.0]))
    with pytest.raises(
        InputError, match=r"dynamic moment on joint 5 reaches .* over the drive's limit of 19\.6"
    ):
        Plant(payload=make_payload(5.0, [0.0, 0.0, edge + 2.0]))
    side = load_limit_mm(make_payload(5.0, [1.0, 0.0, 0.0]), LIMITS)
    with pytest.raises(InputError, match=r"dynamic moment on joint 6"):
        Plant(payload=make_payload(5.0, [side + 2.0, 0.0, 0.0]))
    assert load_limit_mm(make_payload(1.0, [0.0, 0.0, 1.0]), LIMITS) > edge  # lighter goes further


def test_an_accepted_load_at_the_edge_holds_without_saturating_the_wrist() -> None:
    """5 kg just inside the diagram's edge, held at rest in the pose where its weight loads joint 5
    most (axis 6 horizontal), for 0.5 s: joints 4-6 stay within their drives, joint 5 well loaded."""
    load = make_payload(5.0, [0.0, 0.0, load_limit_mm(make_payload(5.0, [0.0, 0.0, 1.0]), LIMITS) - 1.0])
    plant = Plant(payload=load)
    home = read_model_facts().home
    candidates = [home + np.array([0.0, 0.0, 0.0, 0.0, q5, 0.0]) for q5 in np.radians([-90, -45, 0, 45, 90])]
    held = [plant.inverse_dynamics(q[None], np.zeros((1, 6)), np.zeros((1, 6)))[0] for q in candidates]
    q0 = candidates[int(np.argmax([abs(t[4]) for t in held]))]
    plant.reset(q0)
    peak = np.zeros(6)
    for _ in range(int(0.5 / plant.timestep)):
        mujoco.mj_step(plant.model, plant.data)
        peak = np.maximum(peak, np.abs(plant.data.sensordata[plant.sensor_force]))
    ratio = peak / plant.force_limit
    assert (ratio[3:] < 1.0).all()
    assert ratio[4] > 0.6  # joint 5 peaks at 0.86 of its limit (0.74 static, plus settling): a real test
    assert np.abs(plant.data.qpos - q0).max() < 0.01  # it held (a position servo sags a few mrad)
