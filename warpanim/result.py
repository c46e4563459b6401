"""``Result``: what a run produced for one character model, ready to export.

    res = wa.Result.from_simulation(sim, scheduler)   # needs Simulation(..., fps=...)
    res.times [F] (s), res.q [F, N, nq], res.status [N], res.events, res.fps
    res.save("out/run.npz"); wa.Result.load("out/run.npz", character)

Instance i is variant i % V of ``character``.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from .atomic import atomic_path


@dataclasses.dataclass
class Result:
    character: object
    times: np.ndarray  # [F] s
    q: np.ndarray  # [F, N, nq]
    status: np.ndarray  # [N] scheduler status (0 running, 1 done, 2 failed, 3 broken)
    fps: float
    events: np.ndarray | None = None
    name: str = ""

    @property
    def num_instances(self) -> int:
        return self.q.shape[1]

    @classmethod
    def from_simulation(cls, sim, scheduler=None, name: str = ""):
        if not sim.fps:
            raise ValueError("the simulation records no frames: create it with fps=...")
        times, q = sim.frames()
        if scheduler is not None:
            status, events = scheduler.status.copy(), scheduler.events
        else:
            status, events = np.where(sim.status == 0, 1, 3).astype(np.int8), None
        return cls(sim.ch, times, q, status, sim.fps, events, name or sim.ch.name)

    def scales(self) -> np.ndarray:
        """Body scale of each instance [N] (its variant's)."""
        s = self.character.body_scale
        return s[np.arange(self.num_instances) % len(s)]

    def save(self, path):
        """Every trajectory as a raw NPZ (times, q, status, events, fps, dof names), atomically."""
        with atomic_path(path) as tmp:
            with open(tmp, "wb") as f:
                np.savez_compressed(f, times=self.times, q=self.q, status=self.status, fps=self.fps,
                                    events=self.events if self.events is not None else np.zeros(0),
                                    dof_names=np.array(self.character.dof_names), name=self.name,
                                    model=str(self.character.source), body_scale=self.character.body_scale)

    @classmethod
    def load(cls, path, character=None):
        """A saved result; without a character, the saved model with the saved body scales."""
        with np.load(path, allow_pickle=False) as z:
            if character is None:
                from .character import load_character
                character = load_character(str(z["model"]))
                if len(z["body_scale"]) > 1 or z["body_scale"][0] != 1:
                    character = character.with_variants(body_scale=z["body_scale"])
            if list(z["dof_names"]) != list(character.dof_names):
                raise ValueError(f"{path}: saved for other DOFs than character '{character.name}' has")
            return cls(character, z["times"], z["q"], z["status"], float(z["fps"]),
                       z["events"] if len(z["events"]) else None, str(z["name"]))
