"""Layer 4: MuJoCo models and plants, scenes, scenarios, stand-ins, SITL bridges and the CLI.

The core's own reference plants (a point mass in R³ and a free rigid body on SE(3), integrated
with small-step RK4) live in :mod:`sims.plants`; the scenario registry in :mod:`sims.scenarios`.
"""
