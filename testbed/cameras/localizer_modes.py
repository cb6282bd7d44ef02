"""The localizer modes by name (docs/design.md "Registries"): ``truth``, the true pose plus
noise (``testbed.sensors.localizer``), and the camera modes (docs/cameras.md "The localizer"):
``analytic`` (marker corners projected through the camera model with pixel noise, no image),
``planar`` and ``pybullet`` (frames rendered by ``PlanarRenderer`` or ``PyBulletRenderer`` and
searched with ArUco). A mode from another package registers its ``LocalizerSpec`` under the
entry point group ``lcs_testbed.localizers``. Nothing here imports OpenCV or PyBullet: a
mode's builder and renderer do, when a scenario runs it.
"""

from __future__ import annotations

import numpy as np

from testbed.cameras.settings import CameraSettings
from testbed.errors import UsageError
from testbed.registry import Registry
from testbed.sensors.localizer import TRUTH_MODE, CameraLocalizerSettings, LocalizerSpec

__all__ = ["LOCALIZERS", "camera_modes", "make_renderer", "rendered_modes"]


def _planar(setup, n_robots: int, rng: np.random.Generator):
    from testbed.cameras.planar import PlanarRenderer

    return PlanarRenderer(setup, n_robots, rng)


def _bullet(setup, n_robots: int, rng: np.random.Generator):
    from testbed.cameras.bullet import PyBulletRenderer

    return PyBulletRenderer(setup, n_robots, rng)


def _camera_localizer(renderer):
    """The builder of a camera mode that renders its frames with ``renderer`` (None: the
    analytic mode, no image)."""
    def build(settings: CameraLocalizerSettings, cameras: CameraSettings | None, n_robots: int,
              rng: np.random.Generator):
        from testbed.cameras.mode_localizer import make_camera_localizer  # cv2 only when asked for

        return make_camera_localizer(settings, cameras, n_robots, rng, renderer)

    return build


LOCALIZERS: Registry[LocalizerSpec] = Registry("localizer mode", "lcs_testbed.localizers",
                                               LocalizerSpec)
"""The localizer modes, by the name a scenario's ``localizer.mode`` uses."""
LOCALIZERS.register(TRUTH_MODE)
LOCALIZERS.register(LocalizerSpec("analytic", CameraLocalizerSettings, _camera_localizer(None),
                                  cameras=True))
LOCALIZERS.register(LocalizerSpec("planar", CameraLocalizerSettings, _camera_localizer(_planar),
                                  cameras=True, renderer=_planar))
LOCALIZERS.register(LocalizerSpec("pybullet", CameraLocalizerSettings,
                                  _camera_localizer(_bullet), cameras=True, renderer=_bullet))


def camera_modes() -> tuple[str, ...]:
    """The modes that read ``[cameras]``."""
    return tuple(spec.name for spec in LOCALIZERS.specs() if spec.cameras)


def rendered_modes() -> tuple[str, ...]:
    """The modes that render frames."""
    return tuple(spec.name for spec in LOCALIZERS.specs() if spec.renderer is not None)


def make_renderer(mode: str, setup, n_robots: int, rng: np.random.Generator):
    """The renderer of the rendered mode ``mode`` for ``n_robots`` robots seen by ``setup``."""
    renderer = LOCALIZERS.get(mode).renderer
    if renderer is None:
        raise UsageError(f"renderer {mode!r} is not one of "
                         f"{', '.join(map(repr, rendered_modes()))}")
    return renderer(setup, n_robots, rng)
