"""Run a scenario with either truth plant, for any noise seed (``pamgen simulate``).

``truth.model = "consistent"`` runs :func:`pamgen.sim.simulate.run_c` (the model-consistent truth,
``sim/csim/sim_loop.c``); ``"independent"`` runs :class:`pamgen.sim.rig_loop.LoopRunner` (the
independent plant, ``sim/rig/csrc/rig_loop.c``).  Both are the one C harness
(``sim/csim/harness_loop.h``) with the generated C controller.
"""

from __future__ import annotations

import dataclasses

from pamgen.model.truth.setup import pressure_noise
from pamgen.sim.rig_loop import LoopRunner, rig_vector
from pamgen.sim.rig_loop import pressure_noise as rig_noise
from pamgen.sim.scenario import Scenario
from pamgen.sim.simulate import SimInputs, SimResult, run_c, sim_inputs


class ScenarioRunner:
    """Closed-loop runs of one scenario that differ in noise seed and outer loop on/off.

    Parameters
    ----------
    sc : Scenario
        The scenario.
    """

    def __init__(self, sc: Scenario) -> None:
        self.sc = sc
        self.independent = sc.truth["model"] == "independent"
        self._inputs: dict[bool, SimInputs] = {}
        if self.independent:
            self._loop = LoopRunner.for_scenario(sc)
            self._rig = rig_vector(sc)

    def run(
        self, control_on: bool = True, seed: int | None = None, noise: bool = True
    ) -> SimResult:
        """One run.

        Parameters
        ----------
        control_on : bool
            False: outer loop off.
        seed : int, optional
            Noise seed (default: the scenario's).
        noise : bool
            False: no pressure noise (every other imperfection stays).

        Returns
        -------
        SimResult
            The record.
        """
        tr = self.sc.truth
        s = tr["seed"] if seed is None else int(seed)
        sigma = tr["pressure_noise_Pa"] if noise else 0.0
        if self.independent:
            return self._loop.run(self._rig, rig_noise(self.sc.n_steps, sigma, s), control_on)
        truth = {**tr, "seed": s, "pressure_noise_Pa": sigma}
        sc = dataclasses.replace(self.sc, truth=truth)
        # the runs differ only in their noise sequence (and the outer loop): the parameters,
        # the initial state, the configuration and the library are prepared once
        base = self._inputs.get(control_on)
        if base is None:
            base = self._inputs[control_on] = sim_inputs(sc, control_on)
        si = dataclasses.replace(base, noise=pressure_noise(sc.n_steps, sigma, s))
        return run_c(sc, control_on=control_on, inputs=si)
