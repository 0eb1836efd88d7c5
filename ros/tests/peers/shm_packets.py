"""ctypes mirrors of demeter_msgs::shm (msgs/src/shm.rs): the layout both sides must share."""

import ctypes

import iceoryx2 as iox2

NAME_LEN, MAX_BODIES, MAX_BELTS, MESSAGE_LEN = 32, 8, 8, 128
SUBSCRIBER_BUFFER = 256  # demeter_msgs::shm::SUBSCRIBER_BUFFER


class BodyPacket(ctypes.Structure):
    _fields_ = [
        ("name", ctypes.c_uint8 * NAME_LEN),
        ("pose", ctypes.c_double * 7),
        ("twist", ctypes.c_double * 6),
        ("wrench", ctypes.c_double * 6),
        ("contacts", ctypes.c_uint32),
        ("reserved", ctypes.c_uint32),
    ]


class BeltPacket(ctypes.Structure):
    _fields_ = [("name", ctypes.c_uint8 * NAME_LEN), ("speed", ctypes.c_double)]


class CouplingPacket(ctypes.Structure):
    _fields_ = [
        ("seq", ctypes.c_uint64),
        ("window", ctypes.c_uint64),
        ("sim_time", ctypes.c_double),
        ("status", ctypes.c_uint32),
        ("n_bodies", ctypes.c_uint32),
        ("n_belts", ctypes.c_uint32),
        ("reserved", ctypes.c_uint32),
        ("bodies", BodyPacket * MAX_BODIES),
        ("belts", BeltPacket * MAX_BELTS),
        ("message", ctypes.c_uint8 * MESSAGE_LEN),
    ]

    @staticmethod
    def type_name():
        return "DemeterCouplingPacket"


assert ctypes.sizeof(CouplingPacket) == 2024


def name(s):
    b = (ctypes.c_uint8 * NAME_LEN)()
    for i, c in enumerate(s.encode()):
        b[i] = c
    return b


def text(arr):
    return bytes(arr).split(b"\0")[0].decode()


def node(prefix):
    """An iceoryx2 node whose files carry `prefix` (each test its own)."""
    cfg = iox2.config.default()
    cfg.global_cfg.prefix = iox2.FileName.new(prefix)
    return iox2.NodeBuilder.new().config(cfg).create(iox2.ServiceType.Ipc)
