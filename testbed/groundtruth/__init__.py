"""Ground truth: flow maps, FTLE fields and ridges, PIM-triple manifolds, curve distances.

Everything returns plain arrays (or small frozen results holding arrays);
nothing here is visible to the robots (docs/design.md "The one rule of the layout").
"""

from testbed.groundtruth.ftle import Grid, ftle, ftle_from_flow_map, ftle_series
from testbed.groundtruth.integrate import (
    advect,
    escape_times,
    flow_rate,
    integration_box,
    rk4_steps,
    wall_policy,
)
from testbed.groundtruth.manifold import manifold
from testbed.groundtruth.pim import (
    WALLS,
    PimError,
    PimTriple,
    TriplePath,
    manifold_point,
    propagate_triple,
    refine_triple,
)
from testbed.groundtruth.polylines import (
    Projection,
    Segments,
    distance_to_polyline,
    project,
    side_of_polyline,
)
from testbed.groundtruth.ridges import ridges

__all__ = [
    "WALLS",
    "Grid",
    "PimError",
    "PimTriple",
    "Projection",
    "Segments",
    "TriplePath",
    "advect",
    "distance_to_polyline",
    "escape_times",
    "flow_rate",
    "ftle",
    "ftle_from_flow_map",
    "ftle_series",
    "integration_box",
    "manifold",
    "manifold_point",
    "project",
    "propagate_triple",
    "refine_triple",
    "ridges",
    "rk4_steps",
    "side_of_polyline",
    "wall_policy",
]
