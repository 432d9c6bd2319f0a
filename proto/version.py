"""Protocol version of the pdqik wire contract.

The version changes only on a breaking change of pdqik.proto (a field renumbered,
retyped or given a new meaning). Adding fields or appending Status values does
not change it: receivers ignore unknown fields. The same number is the proto enum
value ``PROTOCOL_VERSION_CURRENT``, so C++/Rust clients read it from the contract;
tests/proto/test_generated.py checks the two agree.
"""

from __future__ import annotations

#: The version this package speaks and writes into every message.
PROTOCOL_VERSION: int = 2

#: The revision of protocol 2 this package follows (RobotInfo.contract_revision; pdqik.proto's
#: "Versions" lists what each revision added).
CONTRACT_REVISION: int = 3

#: Versions a receiver built from this package accepts.
SUPPORTED_PROTOCOL_VERSIONS: frozenset[int] = frozenset({PROTOCOL_VERSION})

#: The proto package name; also the prefix of every message's full name, which a
#: sender may put into the Zenoh encoding schema (e.g. "pdqik.v2.Solution").
PROTO_PACKAGE: str = "pdqik.v2"
