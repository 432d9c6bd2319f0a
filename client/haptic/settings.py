"""The settings of one haptic run, each part in the module that uses it."""

from __future__ import annotations

from dataclasses import dataclass, field

from pdqik.client.connection import DEFAULT_APPROACH_TIMEOUT_S
from pdqik.client.errors import ClientOptionsError
from pdqik.client.haptic.checks import check_range
from pdqik.client.haptic.clutch import ClutchSettings
from pdqik.client.haptic.fixtures import FixtureSettings
from pdqik.client.haptic.force import SpringLaw
from pdqik.client.haptic.freshness import FreshnessSettings
from pdqik.client.haptic.mapping import MappingSettings
from pdqik.client.haptic.passivity import PassivitySettings
from pdqik.common.clock import DEFAULT_SPIN_US
from pdqik.proto.pose import Pose


@dataclass(frozen=True)
class HapticSettings:
    """Everything one run of the haptic loop needs.

    Attributes:
        rate_hz: Loop rate, Hz.
        seconds: Stop after this long, s (None: when the device finishes, or on Ctrl-C).
        spring: The link's spring and the force limits (force.py).
        fixtures: The boundary wall and the LIMITED resistance (fixtures.py).
        passivity: The passivity observer and controller (passivity.py).
        freshness: The staleness limit (freshness.py).
        mapping: Scale, orientation, frame (mapping.py).
        clutch: Clutch and homing (clutch.py).
        start_pose: Where the robot is brought before the first engage of a device that is not
            absolute (its first engage anchors there), base frame, mm (None: absolute devices
            start at their own first pose).
        torque_stiffness_nm_per_rad: The torque spring of a device with an active wrist, N m
            per rad of the robot's orientation shortfall (0: no torque).
        delay_ms: An injected round trip inside this process (link.DelayLine), ms (0: none).
        sim_time: The loop's clock counts ticks (each one period) instead of reading the
            monotonic clock: delays, ages, the simulated hand and the figures are then the
            same on any machine; the ticks are still paced in real time.
        spin_us: Busy-wait before each deadline, us.
        line_every_s: Live line period on stderr, s (0: none).
        drain_s: After the last tick, wait this long for outstanding solutions, s.
        approach_timeout_s: Before the first tick, stream the first pose with zero force until
            the robot has settled there (RobotClient.approach), for at most this long, s (0:
            start at once, wherever the robot is).
    """

    rate_hz: float = 1000.0
    seconds: float | None = None
    spring: SpringLaw = field(default_factory=SpringLaw)
    fixtures: FixtureSettings = field(default_factory=FixtureSettings)
    passivity: PassivitySettings = field(default_factory=PassivitySettings)
    freshness: FreshnessSettings = field(default_factory=FreshnessSettings)
    mapping: MappingSettings = field(default_factory=MappingSettings)
    clutch: ClutchSettings = field(default_factory=ClutchSettings)
    start_pose: Pose | None = None
    torque_stiffness_nm_per_rad: float = 0.05
    delay_ms: float = 0.0
    sim_time: bool = False
    spin_us: float = DEFAULT_SPIN_US
    line_every_s: float = 1.0
    drain_s: float = 0.2
    approach_timeout_s: float = DEFAULT_APPROACH_TIMEOUT_S

    def __post_init__(self) -> None:
        check_range("rate_hz", self.rate_hz, 1.0, 10_000.0, "Hz")
        if self.seconds is not None:
            check_range("seconds", self.seconds, 0.0, 1e7, "s")
        if not self.approach_timeout_s >= 0.0:
            raise ClientOptionsError(
                f"approach_timeout_s = {self.approach_timeout_s!r}, allowed >= 0 s (0: no approach)"
            )
        check_range("torque_stiffness_nm_per_rad", self.torque_stiffness_nm_per_rad, 0.0, 100.0, "N m/rad")
        check_range("delay_ms", self.delay_ms, 0.0, 10_000.0, "ms")
        check_range("line_every_s", self.line_every_s, 0.0, 3600.0, "s")
        check_range("drain_s", self.drain_s, 0.0, 60.0, "s")

    @property
    def period_s(self) -> float:
        """One tick, s."""
        return 1.0 / self.rate_hz
