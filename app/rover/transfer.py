"""Mission transfers to the vehicle: one at a time, each read back and checked.

MAVSDK folds MAVLink's mission results together (an unsupported frame is just
UNSUPPORTED), so the link also feeds `MissionTransfers` the vehicle's MISSION_ACK and
MISSION_REQUEST_INT, which name the MAVLink result and the item it refused. Known
upload failures in the field (partial or silent uploads, old waypoints surviving a
failed one) are why every upload is downloaded again and compared item by item; PX4
acknowledges some missions its feasibility check then rejects, which shows only in
MISSION_CURRENT and STATUSTEXT, so the transfer waits for those too.
"""

from __future__ import annotations

import asyncio
import contextlib
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from mavsdk.plugins.mission_raw import MissionItem, MissionRawError
from tenacity import (
    AsyncRetrying,
    retry_if_exception,
    stop_after_attempt,
    stop_after_delay,
    wait_fixed,
)

from app.errors import Conflict, RoverUnavailable
from app.rover.protocol import MISSION_RESULTS, MissionItemSpec, checksum, first_difference


@dataclass(frozen=True)
class UploadReport:
    """A transfer the vehicle holds: items sent, seconds, and the read-back's checksum."""

    count: int
    seconds: float
    sent_checksum: str
    read_checksum: str

    @property
    def verified(self) -> bool:
        return self.sent_checksum == self.read_checksum


def _upload_again(exc: BaseException) -> bool:
    """An upload worth sending again: MAVSDK learns that the vehicle speaks MISSION_INT
    from its AUTOPILOT_VERSION a moment after it first appears; a transfer that timed out
    (a lossy link, or a vehicle that has just come back: a test's first upload to a
    restarted simulator timed out once) is tried again: for up to 5 s in all."""
    if not isinstance(exc, MissionRawError):
        return False
    return exc.result.name in ("INT_MESSAGES_NOT_SUPPORTED", "TIMEOUT", "BUSY")


class MissionTransfers:
    """The mission transfers of one vehicle (its MAVSDK mission_raw plugin)."""

    def __init__(
        self,
        mission: Any,
        current: Callable[[], dict[str, int]],
        texts_since: Callable[[float], str],
        url: str,
    ) -> None:
        self.mission, self.current, self.texts_since, self.url = mission, current, texts_since, url
        self.last_requested: int | None = None
        self.last_ack: int | None = None
        self._lock = asyncio.Lock()

    async def cancel(self) -> bool:
        """Cancel an upload under way (MAVSDK tells the vehicle so, and PX4 keeps the
        mission it held): a Stop must not leave a part arriving after it. True when
        there was one."""
        if not self._lock.locked():
            return False
        with contextlib.suppress(MissionRawError):
            await self.mission.cancel_mission_upload()
        return True

    async def download(self) -> list[MissionItemSpec]:
        back = await self.mission.download_mission()
        return [
            MissionItemSpec(**{k: getattr(b, k) for k in MissionItemSpec.__dataclass_fields__})
            for b in back
        ]

    async def transfer(
        self, items: list[MissionItemSpec], after: set[asyncio.Task[Any]] | None = None
    ) -> UploadReport:
        """Upload ``items``, read them back, compare item by item and wait for the vehicle
        to accept them; one transfer at a time, each once the tasks ``after`` are done
        (MAVSDK's mission protocol takes one exchange at a time)."""
        async with self._lock:
            if after:
                await asyncio.wait(after, timeout=3.0)
            raw = [MissionItem(**it.as_dict()) for it in items]
            self.last_requested = self.last_ack = None
            began = time.monotonic()
            try:
                async for attempt in AsyncRetrying(
                    retry=retry_if_exception(_upload_again),
                    wait=wait_fixed(0.1),
                    stop=stop_after_delay(5.0) | stop_after_attempt(50),
                    reraise=True,
                ):
                    with attempt:
                        await self.mission.upload_mission(raw)
            except MissionRawError as exc:
                raise await self._refusal(exc, items) from None
            seconds = time.monotonic() - began
            try:
                got = await self.download()
            except MissionRawError as exc:
                raise Conflict(f"read-back failed: {exc.result.name}") from None
            difference = first_difference(items, got)
            if difference is not None:
                raise Conflict(f"read-back mismatch: {difference}")
            await self._await_accepted(len(items), began)
            return UploadReport(len(items), seconds, checksum(items), checksum(got))

    async def _refusal(self, exc: MissionRawError, items: list[MissionItemSpec]) -> Exception:
        if exc.result.name == "TIMEOUT":
            return RoverUnavailable(
                f"the upload to {self.url} timed out: the rover did not answer in time"
            )
        for _ in range(20):  # the ACK reaches our subscription on its own path
            if self.last_ack is not None:
                break
            await asyncio.sleep(0.01)
        seq = self.last_requested
        item = items[seq] if seq is not None and seq < len(items) else None
        where = f" at item {seq} ({item.name})" if item is not None else ""
        why = MISSION_RESULTS.get(self.last_ack or -1, exc.result.name)
        return Conflict(f"the vehicle refused the mission{where}: {why}")

    async def _await_accepted(self, count: int, began: float) -> None:
        """Wait for PX4 to report the mission it checked: NO_MISSION with a reason (its
        feasibility check refused it) is a refusal at once; a silent NO_MISSION can be a
        MISSION_CURRENT sent before the check ran (seen once in CI), so only one that
        lasts the whole wait is."""
        deadline = time.monotonic() + 3.0
        refused = False
        while time.monotonic() < deadline:
            cur = self.current()
            if cur.get("total") == count and cur.get("state", 0) != 0:
                refused = cur["state"] == 1
                if not refused:
                    return
                words = self.texts_since(began)
                if words:
                    raise Conflict(f"the vehicle stored the mission but will not run it: {words}")
            await asyncio.sleep(0.05)
        if refused:
            raise Conflict("the vehicle stored the mission but will not run it: no reason given")
