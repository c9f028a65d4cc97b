"""A scene turned as a rigid body, for the tests that drop-shape measurements do not depend on
the wall's orientation (test_drop_shape.py, test_shape_fit.py)."""
import dataclasses
import math

import jax.numpy as jnp
import numpy as np

from sphjax.geometry import Plane, Union, components
from sphjax.model import Domain


def rotated(scene, alpha, centre=(0.3, -0.2)):
    """``scene`` turned by α (degrees) about ``centre``: every position, the walls' planes and the
    gravity, in a non-periodic box reaching 1 beyond the turned particles (the walls must be
    planes or a union of planes)."""
    a = math.radians(alpha)
    rot = np.array([[math.cos(a), -math.sin(a)], [math.sin(a), math.cos(a)]])
    c = np.asarray(centre)
    x = (np.asarray(scene.state.position) - c) @ rot.T + c
    planes = tuple(Plane(tuple(rot @ (np.asarray(p.point) - c) + c), tuple(rot @ np.asarray(p.normal)))
                   for p in components(scene.walls))
    domain = Domain(tuple(x.min(0) - 1.0), tuple(x.max(0) + 1.0), (False, False))
    gravity = jnp.asarray(rot @ np.asarray(scene.params.gravity), scene.params.gravity.dtype)
    return scene.replace(state=scene.state.replace(position=jnp.asarray(x, scene.state.position.dtype)),
                         walls=Union(planes), params=scene.params.replace(gravity=gravity),
                         model=dataclasses.replace(scene.model, domain=domain))
