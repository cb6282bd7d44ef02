"""lcs-testbed: the world around the robots (flows, simulators, sensors,
ground truth, metrics, scenarios, runs and the CLI). Imports ``robots``.

``__version__`` is read from the installed metadata when first asked for, so that importing
the package stays cheap and the CLI's signal handling is in place before the slow imports
(``testbed.cli``)."""


def __getattr__(name: str) -> str:
    if name != "__version__":
        raise AttributeError(f"module 'testbed' has no attribute {name!r}")
    from importlib.metadata import PackageNotFoundError, version

    try:
        found = version("lcs-testbed")
    except PackageNotFoundError:  # running from a source tree that is not installed
        found = "0.0.0+unknown"
    globals()["__version__"] = found
    return found
