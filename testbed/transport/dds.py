"""Cyclone DDS, as the world node and the robot nodes use it (docs/hardware.md "DDS").

Unless the user configures Cyclone DDS (``CYCLONEDDS_URI``), the testbed's processes talk over
the loopback interface only, multicast off and discovery by unicast to 127.0.0.1: the nodes of a
run on one machine find each other without touching the network, and a run never hears another
machine's. For robots on a real network set ``CYCLONEDDS_URI`` to that network's configuration.
QoS: reliable, volatile, keep-last history; a reliable writer never blocks on a reader that died.
"""

from __future__ import annotations

import os

from cyclonedds.domain import DomainParticipant
from cyclonedds.pub import DataWriter
from cyclonedds.qos import Policy, Qos
from cyclonedds.sub import DataReader
from cyclonedds.topic import Topic
from cyclonedds.util import duration

__all__ = ["FAST_ACKS", "LOOPBACK", "HISTORY", "participant", "reader", "writer"]

LOOPBACK = ('<CycloneDDS><Domain Id="any"><General><Interfaces><NetworkInterface name="lo"/>'
            '</Interfaces><AllowMulticast>false</AllowMulticast></General><Discovery>'
            '<ParticipantIndex>auto</ParticipantIndex><MaxAutoParticipantIndex>100'
            '</MaxAutoParticipantIndex><Peers><Peer address="127.0.0.1"/></Peers></Discovery>'
            '</Domain></CycloneDDS>')
"""The configuration the testbed uses when ``CYCLONEDDS_URI`` is unset (module docstring)."""

FAST_ACKS = ('<CycloneDDS><Domain Id="any"><Internal><HeartbeatInterval min="1ms" '
             'minsched="1ms" max="100ms">2ms</HeartbeatInterval></Internal></Domain>'
             '</CycloneDDS>')
"""Added to the configuration of a process whose writers wait for their readers'
acknowledgements (``localize --publish --clock lockstep``): heartbeats every 2 ms while data is
unacknowledged, where Cyclone's default 100 ms made one wait take 200 ms on loopback (3 ms
with this; docs/hardware.md "The camera network from footage")."""

HISTORY = 64
"""Samples kept per topic and reader: more than one control period's worth of any topic."""

_QOS = Qos(Policy.Reliability.Reliable(duration(seconds=1)), Policy.Durability.Volatile,
           Policy.History.KeepLast(HISTORY))


def participant(domain: int, fast_acks: bool = False) -> DomainParticipant:
    """A participant in DDS domain ``domain`` (ROS_DOMAIN_ID), on loopback unless configured;
    ``fast_acks`` adds ``FAST_ACKS`` to the configuration, whichever it is (the process's first
    participant sets it for the process)."""
    os.environ.setdefault("CYCLONEDDS_URI", LOOPBACK)
    if fast_acks and FAST_ACKS not in os.environ["CYCLONEDDS_URI"]:
        os.environ["CYCLONEDDS_URI"] += "," + FAST_ACKS
    return DomainParticipant(domain)


def writer(dp: DomainParticipant, name: str, kind: type) -> DataWriter:
    """A writer of ``kind`` on DDS topic ``name``."""
    return DataWriter(dp, Topic(dp, name, kind, qos=_QOS), qos=_QOS)


def reader(dp: DomainParticipant, name: str, kind: type) -> DataReader:
    """A reader of ``kind`` on DDS topic ``name``."""
    return DataReader(dp, Topic(dp, name, kind, qos=_QOS), qos=_QOS)
