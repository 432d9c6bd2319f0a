"""The client package's exceptions: one root, one subclass per failure."""

from __future__ import annotations


class ClientError(Exception):
    """Root of every error raised by `pdqik.client`."""


class ServerAbsentError(ClientError):
    """No server holds the robot's liveliness token (it is not running, or not reachable)."""


class ServerUnreachableError(ServerAbsentError):
    """The client's session reached no Zenoh router or peer at all: the message names the cause
    (nothing listens, a TLS failure, a refused session)."""


class RequestTimeoutError(ClientError):
    """A one-shot query (solve, info) got no reply within its timeout."""


class ProtocolMismatchError(ClientError):
    """The server speaks another protocol version, or sent bytes that do not decode."""


class ServerRejectedError(ClientError):
    """The server answered a request with an ErrorReply (the status and message are attached)."""

    def __init__(self, message: str, status: int, sequence: int | None = None) -> None:
        super().__init__(message)
        self.status = status
        self.sequence = sequence


class ServerBusyError(ServerRejectedError):
    """The server refused this client BUSY: every client slot of the robot is taken by a client
    that is steering (RobotInfo.max_clients), or its query queue is full. The server is there."""


class ClientOptionsError(ClientError):
    """A client setting is outside its allowed range."""


class QueryDroppedError(ClientError):
    """A one-shot query ended at once without a reply: the server's query queue was full."""


class ApproachTimeoutError(ClientError):
    """The robot did not reach the approached pose (an OK answer) within the timeout."""
