"""Unitree's G1 DDS types for Python (cyclonedds-python), declared from the field lists of
shared/reference/unitree_g1/dds_interface.md §2, independently of the project's idl/ (which the C++
bridge compiles with idlc). Two independent declarations that exchange samples are what catches a
layout mismatch with the real robot (tests/integration/test_dds_interop.py).

Also: Unitree's CRC over the packed C struct (§5), written from the reference's packing formats
(not from crc.cpp), and the Cyclone configuration that pins DDS to one network interface.
"""

import binascii
import struct
from dataclasses import dataclass, field

from cyclonedds.idl import IdlStruct
from cyclonedds.idl import types as t
from cyclonedds.idl.annotations import final

HG = "unitree_hg.msg.dds_."
API = "unitree_api.msg.dds_."


@dataclass
@final
class MotorCmd_(IdlStruct, typename=HG + "MotorCmd_"):
    mode: t.uint8 = 0
    q: t.float32 = 0.0
    dq: t.float32 = 0.0
    tau: t.float32 = 0.0
    kp: t.float32 = 0.0
    kd: t.float32 = 0.0
    reserve: t.uint32 = 0


@dataclass
@final
class LowCmd_(IdlStruct, typename=HG + "LowCmd_"):
    mode_pr: t.uint8 = 0
    mode_machine: t.uint8 = 0
    motor_cmd: t.array[MotorCmd_, 35] = field(default_factory=lambda: [MotorCmd_() for _ in range(35)])
    reserve: t.array[t.uint32, 4] = field(default_factory=lambda: [0] * 4)
    crc: t.uint32 = 0


@dataclass
@final
class MotorState_(IdlStruct, typename=HG + "MotorState_"):
    mode: t.uint8 = 0
    q: t.float32 = 0.0
    dq: t.float32 = 0.0
    ddq: t.float32 = 0.0
    tau_est: t.float32 = 0.0
    temperature: t.array[t.int16, 2] = field(default_factory=lambda: [0, 0])
    vol: t.float32 = 0.0
    sensor: t.array[t.uint32, 2] = field(default_factory=lambda: [0, 0])
    motorstate: t.uint32 = 0
    reserve: t.array[t.uint32, 4] = field(default_factory=lambda: [0] * 4)


@dataclass
@final
class IMUState_(IdlStruct, typename=HG + "IMUState_"):
    quaternion: t.array[t.float32, 4] = field(default_factory=lambda: [1.0, 0.0, 0.0, 0.0])
    gyroscope: t.array[t.float32, 3] = field(default_factory=lambda: [0.0] * 3)
    accelerometer: t.array[t.float32, 3] = field(default_factory=lambda: [0.0] * 3)
    rpy: t.array[t.float32, 3] = field(default_factory=lambda: [0.0] * 3)
    temperature: t.int16 = 0


@dataclass
@final
class LowState_(IdlStruct, typename=HG + "LowState_"):
    version: t.array[t.uint32, 2] = field(default_factory=lambda: [0, 0])
    mode_pr: t.uint8 = 0
    mode_machine: t.uint8 = 0
    tick: t.uint32 = 0
    imu_state: IMUState_ = field(default_factory=IMUState_)
    motor_state: t.array[MotorState_, 35] = field(default_factory=lambda: [MotorState_() for _ in range(35)])
    wireless_remote: t.array[t.uint8, 40] = field(default_factory=lambda: [0] * 40)
    reserve: t.array[t.uint32, 4] = field(default_factory=lambda: [0] * 4)
    crc: t.uint32 = 0


@dataclass
@final
class HandCmd_(IdlStruct, typename=HG + "HandCmd_"):
    motor_cmd: t.sequence[MotorCmd_] = field(default_factory=list)
    reserve: t.array[t.uint32, 4] = field(default_factory=lambda: [0] * 4)


@dataclass
@final
class PressSensorState_(IdlStruct, typename=HG + "PressSensorState_"):
    pressure: t.array[t.float32, 12] = field(default_factory=lambda: [0.0] * 12)
    temperature: t.array[t.float32, 12] = field(default_factory=lambda: [0.0] * 12)
    lost: t.uint32 = 0
    reserve: t.uint32 = 0


@dataclass
@final
class HandState_(IdlStruct, typename=HG + "HandState_"):
    motor_state: t.sequence[MotorState_] = field(default_factory=list)
    press_sensor_state: t.sequence[PressSensorState_] = field(default_factory=list)
    imu_state: IMUState_ = field(default_factory=IMUState_)
    power_v: t.float32 = 0.0
    power_a: t.float32 = 0.0
    system_v: t.float32 = 0.0
    device_v: t.float32 = 0.0
    error: t.array[t.uint32, 2] = field(default_factory=lambda: [0, 0])
    reserve: t.array[t.uint32, 2] = field(default_factory=lambda: [0, 0])


@dataclass
@final
class RequestIdentity_(IdlStruct, typename=API + "RequestIdentity_"):
    id: t.int64 = 0
    api_id: t.int64 = 0


@dataclass
@final
class RequestLease_(IdlStruct, typename=API + "RequestLease_"):
    id: t.int64 = 0


@dataclass
@final
class RequestPolicy_(IdlStruct, typename=API + "RequestPolicy_"):
    priority: t.int32 = 0
    noreply: bool = False


@dataclass
@final
class RequestHeader_(IdlStruct, typename=API + "RequestHeader_"):
    identity: RequestIdentity_ = field(default_factory=RequestIdentity_)
    lease: RequestLease_ = field(default_factory=RequestLease_)
    policy: RequestPolicy_ = field(default_factory=RequestPolicy_)


@dataclass
@final
class Request_(IdlStruct, typename=API + "Request_"):
    header: RequestHeader_ = field(default_factory=RequestHeader_)
    parameter: str = ""
    binary: t.sequence[t.uint8] = field(default_factory=list)


@dataclass
@final
class ResponseStatus_(IdlStruct, typename=API + "ResponseStatus_"):
    code: t.int32 = 0


@dataclass
@final
class ResponseHeader_(IdlStruct, typename=API + "ResponseHeader_"):
    identity: RequestIdentity_ = field(default_factory=RequestIdentity_)
    status: ResponseStatus_ = field(default_factory=ResponseStatus_)


@dataclass
@final
class Response_(IdlStruct, typename=API + "Response_"):
    header: ResponseHeader_ = field(default_factory=ResponseHeader_)
    data: str = ""
    binary: t.sequence[t.uint8] = field(default_factory=list)


# ---- CRC (§5): the packed C struct, all words but the crc, MSB-first CRC-32 (MPEG-2) ------------
_LOWCMD_FMT = "<2B2x" + "B3x5fI" * 35 + "4I"  # 1000 bytes = 250 words
_LOWSTATE_FMT = "<2I2B2xI" + "4f3f3f3fh2x" + "B3x4f2hf2II4I" * 35 + "40B" + "4I"  # 2088 bytes = 522 words
assert struct.calcsize(_LOWCMD_FMT) == 1000 and struct.calcsize(_LOWSTATE_FMT) == 2088


def crc32_mpeg2_reference(data: bytes) -> int:
    """CRC-32/MPEG-2 (poly 0x04C11DB7, init 0xFFFFFFFF, MSB first, no reflection, no final XOR),
    bit by bit: the definition (slow; tests check crc32_mpeg2 against it)."""
    crc = 0xFFFFFFFF
    for b in data:
        crc ^= b << 24
        for _ in range(8):
            crc = ((crc << 1) ^ 0x04C11DB7) & 0xFFFFFFFF if crc & 0x80000000 else (crc << 1) & 0xFFFFFFFF
    return crc


_REV8 = bytes(int(f"{b:08b}"[::-1], 2) for b in range(256))


def crc32_mpeg2(data: bytes) -> int:
    """CRC-32/MPEG-2 in C speed: the non-reflected CRC of the data is the bit-reverse of the
    reflected CRC-32 (zlib's, same polynomial reversed) of the bit-reversed bytes, without zlib's
    final XOR."""
    raw = binascii.crc32(data.translate(_REV8)) ^ 0xFFFFFFFF
    return int(f"{raw:032b}"[::-1], 2)


def _word_crc(packed_le: bytes) -> int:
    """Unitree's crc32_core over little-endian words = MPEG-2 over each word's big-endian bytes."""
    words = struct.unpack(f"<{len(packed_le) // 4}I", packed_le)
    return crc32_mpeg2(struct.pack(f">{len(words)}I", *words))


def pack_lowcmd(m: LowCmd_) -> bytes:
    vals: list = [m.mode_pr, m.mode_machine]
    for c in m.motor_cmd:
        vals += [c.mode, c.q, c.dq, c.tau, c.kp, c.kd, c.reserve]
    vals += list(m.reserve)
    return struct.pack(_LOWCMD_FMT, *vals)


def pack_lowstate(m: LowState_) -> bytes:
    i = m.imu_state
    vals: list = [
        *m.version,
        m.mode_pr,
        m.mode_machine,
        m.tick,
        *i.quaternion,
        *i.gyroscope,
        *i.accelerometer,
        *i.rpy,
        i.temperature,
    ]
    for s in m.motor_state:
        vals += [s.mode, s.q, s.dq, s.ddq, s.tau_est, *s.temperature, s.vol, *s.sensor, s.motorstate, *s.reserve]
    vals += list(m.wireless_remote) + list(m.reserve)
    return struct.pack(_LOWSTATE_FMT, *vals)


def lowcmd_crc(m: LowCmd_) -> int:
    return _word_crc(pack_lowcmd(m))


def lowstate_crc(m: LowState_) -> int:
    return _word_crc(pack_lowstate(m))


_DOMAINS: dict = {}


def open_domain(domain_id: int, interface: str):
    """The process's Cyclone domain `domain_id`, bound to `interface` only (created once: a second
    Domain with the same id in one process is refused by Cyclone, and a live one may linger)."""
    from cyclonedds.domain import Domain

    have = _DOMAINS.get(domain_id)
    if have is None:
        _DOMAINS[domain_id] = (Domain(domain_id, cyclone_config(interface)), interface)
    elif have[1] != interface:
        raise ValueError(f"DDS domain {domain_id} is already open on interface {have[1]!r}, not {interface!r}")
    return _DOMAINS[domain_id][0]


def cyclone_config(interface: str) -> str:
    """Cyclone DDS configuration using only this interface (loopback for the fake and tests)."""
    return (
        f'<CycloneDDS><Domain id="any"><General><Interfaces><NetworkInterface name="{interface}"/>'
        f"</Interfaces></General></Domain></CycloneDDS>"
    )


def dex3_mode(motor_id: int, timeout: bool) -> int:
    """Dex3 mode byte: id | status(0x01) << 4 | timeout << 7 (§6)."""
    return (motor_id & 0x0F) | (0x01 << 4) | ((1 if timeout else 0) << 7)
