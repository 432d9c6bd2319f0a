"""Reading a recording back with rerun's own reader (rerun.chunk.RrdReader), column by column."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pyarrow as pa
from rerun.chunk import RrdReader


@dataclass(frozen=True)
class Column:
    """One component of one entity over time, rows in server-clock order.

    Attributes:
        answers: ``answer`` timeline values: the server's answer sequence, one per frame.
        ticks: ``tick`` timeline values (empty for static data).
        times_ns: ``server_time`` timeline values, ns.
        values: The component's value per row (Python lists as Arrow gives them).
    """

    answers: np.ndarray
    ticks: np.ndarray
    times_ns: np.ndarray
    values: list


class Recording:
    """The chunks of the first recording of an .rrd file, grouped by entity path."""

    def __init__(self, path: Path) -> None:
        reader = RrdReader(path)
        self.recordings = reader.recordings()
        self.blueprints = reader.blueprints()
        self.chunks: dict[str, list] = {}
        for chunk in reader.stream():
            self.chunks.setdefault(chunk.entity_path, []).append(chunk)

    @property
    def entity_paths(self) -> set[str]:
        """Every entity path in the recording."""
        return set(self.chunks)

    def static(self, entity: str, component: str) -> list:
        """The static value(s) of a component."""
        out = []
        for chunk in self.chunks.get(entity, []):
            if chunk.is_static:
                batch = chunk.to_record_batch()
                if component in batch.schema.names:
                    out += batch.column(component).to_pylist()
        return out

    def column(self, entity: str, component: str) -> Column:
        """The temporal rows of a component, sorted by server time."""
        answers, ticks, times, values = [], [], [], []
        for chunk in self.chunks.get(entity, []):
            if chunk.is_static:
                continue
            batch = chunk.to_record_batch()
            if component not in batch.schema.names:
                continue
            answers.append(batch.column("answer").to_numpy())
            ticks.append(batch.column("tick").to_numpy())
            times.append(batch.column("server_time").cast(pa.int64()).to_numpy())
            values += batch.column(component).to_pylist()
        if not ticks:
            empty = np.empty(0, np.int64)
            return Column(empty, empty, empty, [])
        a, t, ns = np.concatenate(answers), np.concatenate(ticks), np.concatenate(times)
        order = np.argsort(ns, kind="stable")
        return Column(a[order], t[order], ns[order], [values[i] for i in order])
