"""A camera network from a raw ``[cameras]`` table, as a scenario file would give it."""

from testbed.cameras.layout import CameraSetup, camera_setup
from testbed.cameras.settings import CameraSettings
from testbed.errors import placed
from testbed.validation import Origins, build


def setup_of(table: dict, source: str) -> CameraSetup:
    """``table`` validated as the ``[cameras]`` table of file ``source``, then laid out."""
    origins = Origins(source)
    settings = build(CameraSettings, table, "cameras", origins)
    with placed(origins.of):
        return camera_setup(settings)
