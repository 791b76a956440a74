"""The hanging net: a square grid of particles joined by springs, hung from two or four
corners under gravity and drag. It settles into a catenary-like form, the classic
form-finding model of a hanging chain net (turned upside down, a vault)."""

from __future__ import annotations

import numpy as np

import zora


def grid(rows: int, cols: int, spacing: float) -> tuple[np.ndarray, np.ndarray]:
    """Positions (m) of a ``rows`` x ``cols`` grid in the xy plane and its edge pairs."""
    ii, jj = np.meshgrid(np.arange(rows), np.arange(cols), indexing="ij")
    positions = np.stack([jj.ravel() * spacing, ii.ravel() * spacing,
                          np.zeros(rows * cols)], axis=1)
    index = np.arange(rows * cols).reshape(rows, cols)
    horizontal = np.stack([index[:, :-1].ravel(), index[:, 1:].ravel()], axis=1)
    vertical = np.stack([index[:-1, :].ravel(), index[1:, :].ravel()], axis=1)
    return positions, np.concatenate([horizontal, vertical])


def hanging_net(rows: int = 20, cols: int = 20, spacing: float = 0.5,
                stiffness: float = 100.0, damping: float = 1.0, drag: float = 1.0,
                mass: float = 1.0, corners: int = 4, dt: float = 5e-3,
                integrator: str = "semi-implicit-euler", seed: int = 0) -> zora.Model:
    """Build the hanging net.

    Args:
        rows, cols: particles along y and x.
        spacing: grid spacing and spring rest length (m).
        stiffness: spring stiffness (N/m); damping: spring damping (N s/m).
        drag: viscous drag coefficient on every particle (N s/m).
        mass: mass of each particle (kg).
        corners: 2 (two opposite corners fixed) or 4 (all corners fixed).
        dt: time step (s); integrator: the model's integrator name.
    """
    if rows < 2 or cols < 2:
        raise ValueError("rows and cols must be at least 2")
    if corners not in (2, 4):
        raise ValueError("corners must be 2 or 4")
    model = zora.Model("hanging-net", dt=dt, integrator=integrator, seed=seed)
    positions, pairs = grid(rows, cols, spacing)
    fixed = np.zeros(rows * cols, dtype=bool)
    pinned = [0, rows * cols - 1] if corners == 2 else [0, cols - 1, (rows - 1) * cols,
                                                        rows * cols - 1]
    fixed[pinned] = True
    net = model.add(zora.ParticleGroup("net", positions=positions, masses=mass, fixed=fixed))
    model.add(zora.SpringGroup("edges", net, pairs=pairs, stiffness=stiffness,
                               damping=damping, rest_length=spacing))
    model.add(zora.Gravity(net, name="gravity"))
    model.add(zora.ViscousDrag(net, coefficient=drag, name="drag"))
    return model
