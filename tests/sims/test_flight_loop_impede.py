"""``FlightLoop.impede`` (the fused tick) flies the vehicle as ``FlightLoop.interact`` does with the same law."""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from interaction import PoseReference, SpatialImpedance
from platforms.hexarotor import Allocator
from sims.rigs.hexarotor import FlightLoop, new_sim, vehicle
from sims.rigs.tunings import HEX_IMPEDANCE_GAINS


def test_impede_flies_as_interact_does_and_follows_a_swapped_allocator() -> None:
    """0.3 s under a push on the probe towards a reference 3 cm away, a rotor failing (its allocator swapped
    in) half way: the two loops' poses, twists, rotor thrusts and allocations agree to 1e-9 at every tick."""
    loops = [FlightLoop(new_sim()) for _ in range(2)]
    laws = [SpatialImpedance(HEX_IMPEDANCE_GAINS) for _ in range(2)]
    reference = PoseReference(loops[0].sim.T_world_body * vehicle().body.T_body_tool * pin.SE3(np.eye(3), np.array((0.0, 0.02, 0.03))))
    for loop in loops:
        loop.sim.hand = lambda t: np.array((3.0, 0.0, 0.0))
    for k in range(150):
        if k == 75:
            for loop in loops:
                loop.allocator = Allocator(vehicle(), failed_rotors=(1,))
                loop.sim.failed_rotors = {1}
        loops[0].impede(laws[0], reference)
        loops[1].interact(lambda tool, dynamics: laws[1].step(tool, reference, dynamics))
        fused, generic = (loop.sim.state() for loop in loops)
        np.testing.assert_allclose(fused.T_world_body.homogeneous, generic.T_world_body.homogeneous, rtol=0, atol=1e-9)
        np.testing.assert_allclose(fused.twist_body, generic.twist_body, rtol=0, atol=1e-9)
        np.testing.assert_allclose(fused.thrusts, generic.thrusts, rtol=0, atol=1e-9)
        np.testing.assert_allclose(loops[0].last.thrusts, loops[1].last.thrusts, rtol=0, atol=1e-9)
        assert loops[0].last.saturated == loops[1].last.saturated
    assert loops[0].impedance.allocator is loops[0].allocator
    assert loops[0].last.thrusts[1] == 0.0
    assert laws[0].diagnostics == laws[1].diagnostics
