"""``pdq-ros2 --record FILE.mcap``: the session as a rosbag2 in MCAP, with ROS 2's types.

rosbags writes the bag (its MCAP storage: the ``ros2`` profile, each type's ``ros2msg`` schema,
CDR messages, the rosbag2 metadata as an MCAP metadata record, so that the one file is the whole
bag: ``ros2 bag info FILE.mcap``, Foxglove and ``rosbags.rosbag2.Reader(FILE.mcap)`` read it).
rosbags writes a bag as a folder; the recorder writes it next to FILE and moves the MCAP file into
place when it closes. Not thread-safe: the bridge writes from its worker thread only.
"""

from __future__ import annotations

import shutil
from pathlib import Path

from rosbags.interfaces import Qos, QosDurability, QosHistory, QosLiveliness, QosReliability, QosTime
from rosbags.rosbag2 import StoragePlugin, Writer
from rosbags.rosbag2.storage_mcap import McapWriter
from rosbags.typesys import Stores, get_typestore

from pdqik.client.errors import ClientError
from pdqik.proto.ros2.names import QosProfile, Topic


class RecordingError(ClientError):
    """The recording cannot be written where asked."""


#: The type definitions written into the bag (ROS 2 Jazzy's).
_STORE = Stores.ROS2_JAZZY


def _qos(profile: QosProfile) -> Qos:
    """rosbag2's record of a topic's offered QoS (keep last, volatile, automatic liveliness)."""
    never = QosTime(0, 0)
    return Qos(
        QosHistory.KEEP_LAST,
        profile.depth,
        QosReliability.RELIABLE if profile.reliable else QosReliability.BEST_EFFORT,
        QosDurability.VOLATILE,
        never,
        never,
        QosLiveliness.AUTOMATIC,
        never,
        False,
    )


class BagRecorder:
    """Writes CDR messages of the face's topics into one MCAP file.

    Args:
        path: The MCAP file to write (must not exist; its folder is created).
        topics: The topics that will be recorded.

    Raises:
        RecordingError: the file exists or its folder cannot be written.
    """

    def __init__(self, path: Path, topics: tuple[Topic, ...]) -> None:
        self.path = path
        if path.suffix != ".mcap":
            raise RecordingError(f"--record {str(path)!r}: the file must end in .mcap")
        if path.exists():
            raise RecordingError(f"--record {str(path)!r} exists already; choose a new file name")
        self._folder = path.with_name(f".{path.stem}.bag")
        try:
            path.parent.mkdir(parents=True, exist_ok=True)
            shutil.rmtree(self._folder, ignore_errors=True)
            self._writer = Writer(
                self._folder, version=Writer.VERSION_LATEST, storage_plugin=StoragePlugin.MCAP
            )
            self._writer.open()
        except OSError as exc:
            raise RecordingError(f"--record {str(path)!r} cannot be written: {exc}") from None
        store = get_typestore(_STORE)
        self._connections = {
            t.name: self._writer.add_connection(
                t.name, t.type.name, typestore=store, offered_qos_profiles=(_qos(t.qos),)
            )
            for t in topics
        }
        self.messages = 0

    def write(self, topic: str, time_ns: int, payload: bytes) -> None:
        """Records one CDR message of ``topic`` received or sent at ``time_ns`` (ns since 1970)."""
        self._writer.write(self._connections[topic], time_ns, payload)
        self.messages += 1

    def close(self) -> Path:
        """Finishes the bag and moves its MCAP file to ``path``; returns it."""
        self._writer.close()
        storage = self._writer.storage
        produced = (
            storage.path if isinstance(storage, McapWriter) else self._folder / f"{self._folder.name}.mcap"
        )
        shutil.move(produced, self.path)
        shutil.rmtree(self._folder, ignore_errors=True)
        return self.path
