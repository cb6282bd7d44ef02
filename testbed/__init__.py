"""lcs-testbed: the world around the robots (flows, simulators, sensors,
ground truth, metrics, scenarios, runs and the CLI). Imports ``robots``."""

from importlib.metadata import PackageNotFoundError, version

try:
    __version__ = version("lcs-testbed")
except PackageNotFoundError:  # running from a source tree that is not installed
    __version__ = "0.0.0+unknown"
