"""The part of a serial ``Bus`` that is the same for both vendor SDKs (Dynamixel, Feetech).

The SDKs are used for framing only (checksums/CRC, byte stuffing, the receive state machine);
register values are encoded and decoded here per servo model (``servo_models.to_bytes`` /
``int.from_bytes`` in its byte order), never with the SDKs' word helpers -- whose byte order, in the
Feetech SDK, is a module global. A sync read collects its replies by the ID each carries
(``collect_replies``), so a servo that does not answer costs only its own value.
"""

from __future__ import annotations

import time
from abc import abstractmethod
from collections.abc import Mapping
from types import ModuleType
from typing import ClassVar

from bridge.buses.base import Bus
from bridge.buses.serialport import UrlPort, collect_replies
from bridge.errors import BusError
from bridge.servo_models import Register, to_bytes

__all__ = ["SerialSdkBus"]


class SerialSdkBus(Bus):
    """The part of a ``Bus`` that is the same for both vendor SDKs: the port (``UrlPort``), byte
    counting, draining, and register access through the SDK's framing with bytes encoded here
    (``servo_models.to_bytes`` / ``int.from_bytes``, in each model's byte order), never through the
    SDK's word helpers.

    Subclasses set the packet offsets and provide ``_sdk()``, ``_new_packet_handler()``, ``_rx()``
    and ``_ping()``.
    """

    byte_order: ClassVar[str] = "little"  # for IDs that are not in ``servos`` (scan)
    _ID_AT: ClassVar[int]
    _ERROR_AT: ClassVar[int]
    _DATA_AT: ClassVar[int]
    _SYNC_READ_ARGS: ClassVar[tuple] = ()  # extra arguments of the SDK's syncReadTx
    _port_classes: ClassVar[dict[str, type]] = {}

    def __init__(self, *args, **kw):
        super().__init__(*args, **kw)
        self._port = None
        self._ph = None
        self._seen_written = 0
        self._seen_read = 0

    @abstractmethod
    def _sdk(self) -> ModuleType:
        """The SDK module (dynamixel_sdk or scservo_sdk)."""

    @abstractmethod
    def _new_packet_handler(self):
        """The SDK packet handler for this bus."""

    @abstractmethod
    def _rx(self) -> tuple[list[int], int]:
        """Receive one status packet: (packet, result code)."""

    @abstractmethod
    def _data_length(self, packet: list[int]) -> int:
        """How many data bytes a received status packet carries (from its LEN field)."""

    # ---------------------------------------------------------------- port
    def _open(self) -> None:
        sdk = self._sdk()
        cls = self._port_classes.get(sdk.__name__)
        if cls is None:
            cls = type(f"Url{sdk.__name__}PortHandler", (UrlPort, sdk.PortHandler), {})
            self._port_classes[sdk.__name__] = cls
        port = cls(self.port)
        if port.getCFlagBaud(self.baud) <= 0:
            allowed = [b for b in _CANDIDATE_BAUDS if port.getCFlagBaud(b) > 0]
            raise BusError(
                f"baud {self.baud} is not supported by the {self.protocol} SDK; use one of "
                + ", ".join(map(str, allowed))
            )
        port.fixed_timeout_ms = None if self.timeout_s is None else self.timeout_s * 1000.0
        self._port = port
        self._ph = self._new_packet_handler()
        self._seen_written = self._seen_read = 0
        port.setBaudRate(self.baud)  # opens the port (pyserial errors are OSErrors)

    def _close(self) -> None:
        port, self._port = self._port, None
        if port is not None and port.is_open:
            port.closePort()

    def _drain(self) -> None:
        if self._port is not None and self._port.is_open:
            self._port.drain()

    def _settle(self) -> None:
        """Drain until nothing has arrived for two reply timeouts (``timeout_s``, else the SDK's): a
        reply to a failed try that comes late -- even a retry's reply that is itself late -- is
        dropped here instead of being taken for the answer to the next request. A reply later than
        that can still be taken for the next request of the same length (``Bus.read_present``
        says what that leaves for the drive's reads). Gives up
        waiting after ``_SETTLE_MAX`` timeouts of continuous input."""
        port = self._port
        if port is None or not port.is_open:
            return
        quiet_s = 2 * (self.timeout_s if self.timeout_s is not None else _SDK_TIMEOUT_S)
        self._drain()
        now = time.monotonic()
        deadline, give_up = now + quiet_s, now + _SETTLE_MAX * quiet_s
        while now < deadline:
            if port.ser.in_waiting:
                self._drain()
                deadline = min(time.monotonic() + quiet_s, give_up)
            else:
                time.sleep(_SETTLE_POLL_S)
            now = time.monotonic()

    def _after_io(self) -> None:
        port = self._port
        if port is None:
            return
        # The SDK's "port in use" flag guards against concurrent transactions, which the bus's lock
        # already excludes; an exception inside the SDK leaves it set, so clear it after every hook.
        port.is_using = False
        self.stats.bytes_written += port.bytes_written - self._seen_written
        self.stats.bytes_read += port.bytes_read - self._seen_read
        self._seen_written, self._seen_read = port.bytes_written, port.bytes_read

    def _line_problem(self) -> str | None:
        port = self._port
        if port is not None and port.echo_seen:
            return (
                "an echo came back: the port returns the packets sent to it (a loopback such as loop://, "
                "or a half-duplex adapter without echo suppression); no servo answer can be told apart"
            )
        return None

    # ---------------------------------------------------------------- encoding
    # Every hook below is called for servos of this bus only (``Bus._check_ids``, ``Bus._plan``): each
    # has a model, and so its byte order. (``byte_order`` is for the pings of a scan.)
    def _encode(self, sid: int, reg: Register, raw: int) -> list[int]:
        return list(to_bytes(self.servos[sid], reg, raw))

    def _why(self, result: int) -> str:
        sdk = self._sdk()
        return {
            sdk.COMM_RX_TIMEOUT: "no reply (timeout)",
            sdk.COMM_RX_CORRUPT: "corrupt reply",
            sdk.COMM_TX_FAIL: "could not transmit",
            sdk.COMM_PORT_BUSY: "port busy with another transaction",
        }.get(result, self._ph.getTxRxResult(result) if self._ph else str(result))

    # ---------------------------------------------------------------- hooks
    def _sync_write(self, reg: Register, raw: Mapping[int, int]) -> None:
        # The packet the SDK's GroupSyncWrite would send (ID, data bytes per servo), built directly.
        sdk = self._sdk()
        if raw:
            param: list[int] = []
            servos, size = self.servos, reg.size
            for sid, value in raw.items():
                param.append(sid)
                param.extend(value.to_bytes(size, servos[sid].byte_order))
            result = self._ph.syncWriteTxOnly(self._port, reg.address, size, param, len(param))
        else:
            result = sdk.COMM_NOT_AVAILABLE
        if result != sdk.COMM_SUCCESS:
            raise BusError(f"sync write to servos {sorted(raw)} on {self.port} failed: {self._why(result)}")

    def _sync_read(self, reg: Register, ids: list[int]) -> dict[int, int | None]:
        # The request the SDK's GroupSyncRead would send (the IDs), built directly.
        sdk = self._sdk()
        if ids and self.has_sync_read:
            sent = self._ph.syncReadTx(
                self._port, reg.address, reg.size, list(ids), len(ids), *self._SYNC_READ_ARGS
            )
        else:
            sent = sdk.COMM_NOT_AVAILABLE  # as GroupSyncRead answers on Protocol 1.0
        return self._collect(sent, reg, ids)

    def _read(self, servo_id: int, reg: Register) -> int | None:
        # readTx + our collector rather than readTxRx: the SDK's readTxRx would take a late status of
        # another length (a 2-byte current for a 4-byte position) and slice its CRC in as data.
        result = self._ph.readTx(self._port, servo_id, reg.address, reg.size)
        return self._collect(result, reg, [servo_id])[servo_id]

    def _collect(self, sent: int, reg: Register, ids: list[int]) -> dict[int, int | None]:
        """After a read request went out (SDK result ``sent``): each servo's raw value, or None."""
        sdk = self._sdk()
        if sent != sdk.COMM_SUCCESS:
            for sid in ids:
                self._record_failure(sid, f"read request not sent: {self._why(sent)}")
            return dict.fromkeys(ids)
        got, missing = collect_replies(
            self._rx,
            ids,
            success=sdk.COMM_SUCCESS,
            timeout=sdk.COMM_RX_TIMEOUT,
            id_at=self._ID_AT,
            error_at=self._ERROR_AT,
            data_at=self._DATA_AT,
            size=reg.size,
            data_length=self._data_length,
        )
        out: dict[int, int | None] = {}
        servos, size, status_seen = self.servos, reg.size, self._status_seen
        for sid in ids:
            if sid in got:
                error, data = got[sid]
                status_seen[sid] = error  # _record_status
                if len(data) != size:
                    out[sid] = None
                    self._record_failure(sid, "reply carried no data")
                else:
                    out[sid] = int.from_bytes(data, servos[sid].byte_order)
            else:
                out[sid] = None
                self._record_failure(sid, missing[sid])
        return out

    def _write(self, servo_id: int, reg: Register, raw: int) -> bool:
        data = self._encode(servo_id, reg, raw)
        result, error = self._ph.writeTxRx(self._port, servo_id, reg.address, reg.size, data)
        if result != self._sdk().COMM_SUCCESS:
            self._record_failure(servo_id, self._why(result))
            return False
        self._record_status(servo_id, error)
        return True


_SDK_TIMEOUT_S = 0.034  # the SDKs' own reply timeout: 2 x the 16 ms USB latency timer + 2 ms
_SETTLE_MAX = 10  # a line that never goes quiet stops the settling after this many quiet windows
_SETTLE_POLL_S = 0.0005

_CANDIDATE_BAUDS = (
    9600,
    19200,
    38400,
    57600,
    115200,
    128000,
    250000,
    500000,
    1000000,
    2000000,
    3000000,
    4000000,
)
