"""Shared fixtures: the iCub (floating base) and Panda (fixed base) models, random states."""

from __future__ import annotations

import os

import numpy as np
import pinocchio as pin
import pytest

from ocra_control.robots import load_panda
from ocra_icub import load_model


@pytest.fixture(scope="session")
def icub_template():
    return load_model()


@pytest.fixture()
def icub():
    """A fresh iCub model (floating base), at home."""
    return load_model()


@pytest.fixture()
def panda():
    """A fresh Panda model (fixed base), at home."""
    return load_panda()


def random_state(model, rng: np.random.Generator, spread: float = 0.3, speed: float = 0.5):
    """A configuration near home (inside the joint limits) and a random velocity."""
    q = model.home.copy()
    nb = model.base_dofs
    dq = rng.normal(scale=spread, size=model.nv)
    if nb:
        dq[:6] *= 0.3
    q = pin.integrate(model.model, q, dq)
    lo = model.model.lowerPositionLimit
    hi = model.model.upperPositionLimit
    first = model.nq - model.na
    q[first:] = np.clip(q[first:], lo[first:] + 1e-3, hi[first:] - 1e-3)
    v = rng.normal(scale=speed, size=model.nv)
    return q, v


def pytest_configure(config):
    """Offscreen rendering on the CPU (OSMesa, Debian package libosmesa6) unless the caller
    chose a backend; set before any test imports mujoco, which reads it once."""
    os.environ.setdefault("MUJOCO_GL", "osmesa")


def pytest_collection_modifyitems(config, items):
    """Fast tests first, the slow (closed-loop, end-to-end) ones after."""
    items.sort(key=lambda item: item.get_closest_marker("slow") is not None)
