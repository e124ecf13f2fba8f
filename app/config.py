"""Settings: one pydantic-settings class, environment prefix ``FIELDANT_``."""

from __future__ import annotations

import os
from functools import lru_cache
from pathlib import Path

from pydantic import Field
from pydantic_settings import BaseSettings, SettingsConfigDict


def _default_workers() -> int:
    return max((os.cpu_count() or 2) - 1, 1)


class Settings(BaseSettings):
    """Everything the service reads from its environment.

    ``api_token`` guards the write endpoints when set; ``fieldant serve`` generates one
    into ``data_dir/api-token`` on first start unless ``FIELDANT_AUTH=false``.
    """

    model_config = SettingsConfigDict(env_prefix="FIELDANT_", extra="ignore")

    data_dir: Path = Path("data")
    database_url: str | None = None
    workers: int = Field(default_factory=_default_workers, ge=1, le=64)
    cpu_workers: int = Field(default=2, ge=1, le=64)
    #: how often the irrigation schedules are looked at (app.services.schedules)
    scheduler_tick_s: float = Field(default=30.0, gt=0, le=3600)
    rover_url: str | None = "udpin://0.0.0.0:14540"
    rover_timeout_s: float = Field(default=5.0, gt=0, le=120)
    rover_lost_timeout_s: float = Field(default=30.0, gt=0, le=3600)
    rover_speed_m_s: float = Field(default=1.0, ge=0.8, le=5)
    rover_off_route_m: float = Field(default=3.0, gt=0.5, le=100)
    #: how far into water, obstacles or off the field the guard lets the rover go before
    #: holding it: under the 0.5 m the track must stay within, since PX4's rover brakes
    #: on 0.15-0.2 m (farm: held at 0.28 m, deepest 0.44 m); not lower, as PX4 cuts
    #: corners 0.2 m into no-go ground and each hold costs a recovery (orchard: at 0.13 m,
    #: three holds in one part ended the cruise). The earlier runs in docs/rover.md read
    #: depths 0.125 m too deep (a raster pixel), so held at "0.4" and "0.25" then.
    rover_keep_out_m: float = Field(default=0.3, gt=0, le=10)
    #: the least clearance from no-go ground that PX4's own way back onto a leg may have
    #: after the rover passed a waypoint wide; less, and the link turns it onto the leg
    rover_rejoin_clearance_m: float = Field(default=0.1, ge=-10, le=100)
    #: headland beyond the map's edge that routes may turn on (keeping 0.75 m inside its
    #: end); the guard holds the rover 1 m past it (`app.rover.pilot.EDGE_SLACK_M`). The
    #: edge is no wall: a rover turning back there goes past it, and a farm run held
    #: 0.7 m past it could not turn back without going deeper; put a fence or a ditch
    #: on the map as obstacles
    rover_edge_m: float = Field(default=1.5, ge=0, le=100)
    #: seconds a rover may stand still while its mission should drive it before the
    #: mission is stopped as interrupted (stops and the link's own holds excepted)
    rover_stall_timeout_s: float = Field(default=60.0, gt=0, le=3600)
    #: seconds a start keeps asking while the vehicle denies arming (PX4 does while a
    #: health check fails, for a moment on a busy machine)
    rover_arm_wait_s: float = Field(default=10.0, ge=0, le=120)
    #: seconds an end (or a Stop) waits for the rover to stand still in HOLD before it
    #: disarms it anyway (a disarmed SIH rover coasts on almost without friction)
    rover_brake_timeout_s: float = Field(default=10.0, ge=0, le=120)
    #: seconds the rover is watched after a mission ends, and the metres it may move
    #: meanwhile before it is reported, recorded with the cruise and held
    rover_watch_s: float = Field(default=60.0, ge=0, le=3600)
    rover_watch_limit_m: float = Field(default=1.0, gt=0, le=100)
    acceptance_radius_m: float = Field(default=0.5, gt=0, le=50)
    pump_l_per_s: float = Field(default=0.2, gt=0, le=100)
    pump_actuator_index: int = Field(default=0, ge=0, le=5)
    pump_on_value: float = Field(default=1.0, ge=-1, le=1)
    pump_off_value: float = Field(default=-1.0, ge=-1, le=1)
    pump_servo: int = Field(default=3, ge=1, le=16)
    pump_pwm_off: int = Field(default=1000, ge=800, le=2200)
    pump_pwm_full: int = Field(default=2000, ge=800, le=2200)
    refill_seconds: float = Field(default=60.0, ge=0, le=3600)
    max_first_waypoint_m: float = Field(default=50.0, gt=0)
    mission_capacity: int = Field(default=2000, ge=2)
    api_token: str | None = None
    auth: bool = True
    log_level: str = "info"
    max_upload_mb: float = Field(default=20.0, gt=0, le=1024)
    demo_field: bool = True
    # drivable cells x ants x iterations x rounds; about 5e7 a second on one core
    max_plan_work: float = Field(default=5e10, gt=0)
    job_timeout_s: float = Field(default=3600.0, gt=0)
    job_memory_mb: float = Field(default=2048.0, gt=0)
    progress_interval_s: float = Field(default=0.25, gt=0, le=10)
    #: the dashboard's basemap tiles, e.g. ``https://tile.openstreetmap.org/{z}/{x}/{y}.png``
    #: (respect the provider's terms); empty: no tiles, the page needs no internet
    tile_url: str = Field(default="", pattern=r"^$|^https?://\S*\{z\}\S*\{x\}\S*\{y\}\S*$")
    tile_attribution: str = Field(default="", max_length=500)

    @property
    def sqlalchemy_url(self) -> str:
        return self.database_url or f"sqlite:///{self.data_dir / 'fieldant.db'}"

    @property
    def token_file(self) -> Path:
        return self.data_dir / "api-token"


@lru_cache
def get_settings() -> Settings:
    return Settings()
