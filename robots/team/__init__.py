"""The team: its contract with the world, its settings, the chain formation, the straddlers'
switching, the segment geometry, the go-to command, the one straddle engine and the
copy-per-robot team behind a radio (docs/design.md "One formation, pluggable trackers").

Trackers (``robots.trackers``) plug into the engine through ``robots.team.tracker``.
"""

from robots.team.contract import Mode, TeamCommand, TeamObservation, TeamStrategy, step_teams
from robots.team.settings import TeamSettings

__all__ = ["Mode", "TeamCommand", "TeamObservation", "TeamStrategy", "TeamSettings", "step_teams"]
