"""Settings: scenario files parsed and validated, whole, into the typed settings of each
component (docs/design.md "Settings"). The lowest layer of ``testbed``: it imports no
run machinery."""
