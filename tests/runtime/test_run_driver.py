"""The one driver of compliant-motion runs (`compliant.Run.interval`): its hold and clock, and
the verifier's `simulate` and the scripts' `Simulator` moving a robot alike."""

import math

import numpy as np
import pytest

from mplan.runtime.compliant import Run, simulate
from mplan.runtime.simulator import Simulator
from mplan.runtime.world import World

DEG = math.pi / 180


class FixedNature:
    """Holds `v` for `hold`, counting its decisions."""

    def __init__(self, kind, v, hold):
        self.kind, self.v, self.hold, self.decisions = kind, v, hold, 0

    def choose(self, world, position, contact):
        self.decisions += 1
        return self.v, self.hold


def test_a_hold_spans_intervals_and_is_used_up_by_their_lengths():
    w = World((0, 0, 10, 10))
    run = Run(w, (1.0, 5.0))
    nat = FixedNature("random", 0.0, 0.75)
    lengths = [run.interval(nat, 0.5).length for _ in range(3)]
    # 0.5 of the first hold, its last 0.25, then 0.5 of the second
    assert lengths == pytest.approx([0.5, 0.25, 0.5]) and nat.decisions == 2
    assert run.position == pytest.approx((2.25, 5.0), abs=1e-12)  # unit speed along +x
    assert run.hold_left == pytest.approx(0.25)


def test_a_stuck_interval_uses_its_whole_length_and_the_adversary_stops_at_contacts():
    w = World((0, 0, 10, 10), friction_coefficient=1.0)
    run = Run(w, (5.0, 1.0))
    step = run.interval(FixedNature("random", -90 * DEG, 5.0), 5.0)
    assert step.stuck and step.end_time == pytest.approx(1.0) and step.elapsed == 5.0
    assert run.position == pytest.approx((5.0, 0.0)) and run.hold_left == 0.0
    adv = Run(w, (5.0, 1.0))
    nat = FixedNature("adversarial", -90 * DEG, 5.0)
    step = adv.interval(nat, 5.0)  # ends on touching the floor, a new contact
    assert not step.stuck and step.elapsed == pytest.approx(1.0) and adv.contact.kind == "edge"
    adv.interval(nat, 5.0)
    assert nat.decisions == 2  # the adversary re-decides at every interval, hold or not


@pytest.mark.parametrize("nature", ["random", "extremes"])
@pytest.mark.parametrize("seed", [0, 1, 2])
def test_verifier_and_simulated_robot_move_a_robot_alike(nature, seed):
    """Until the robot sticks, one long `Simulator.move` and a verifier run from the same point
    with the same generator make the same choices, so they come to rest at the same point, bit
    for bit (the simulated robot then stays there: every direction of K sticks)."""
    w = World((0, 0, 10, 10), (("blk", ((4, 4), (6, 4), (6, 6), (4, 6))),),
              friction_coefficient=0.5, control_error=10 * DEG)
    start, u = (4.5, 9.0), -95 * DEG
    sim = Simulator(w, nature=nature, seed=seed, start=start)
    res = simulate(w, [start], u, nature=nature, rng=np.random.default_rng(seed), max_time=40.0,
                   switch_time=sim.switch_time)
    assert res.stuck[0]  # it comes to rest on the block's top or the floor
    sim.move(u, float(res.times[0]) + 2.0)
    assert sim.position == tuple(res.final_positions[0])
