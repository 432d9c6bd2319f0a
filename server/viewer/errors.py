"""The viewer pipeline's exception (frame ring, logger process, Rerun sinks, viewer options)."""

from __future__ import annotations

from pdqik.server.core.errors import ServerError


class ViewerError(ServerError):
    """A viewer setting is out of range, the frame ring is misused, or the logger process failed."""
