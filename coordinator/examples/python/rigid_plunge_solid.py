#!/usr/bin/env python3
"""A structural model written in Python against iceoryx2's Python bindings (0.10), from
docs/PROTOCOL.md alone: a rigid plate whose every node follows the prescribed plunge
z = A0 cos(omega t), omega = 2 pi / tau. It demonstrates that another language can plug in
as the `solid` (`coordinator run --solid-cmd "python3 coordinator/examples/python/
rigid_plunge_solid.py"`); it is a demonstration, not the project's rigid-body model.

Needs `pip install iceoryx2==0.10.0` and Python >= 3.11 (tomllib).
"""

import ctypes
import math
import os
import struct
import sys
import time
import tomllib

import iceoryx2 as iox2

PROTOCOL_VERSION = 2
(
    KIND_INSTANTIATE,
    KIND_SET_UP,
    KIND_DO_STEP,
    KIND_GET_STATE,
    KIND_SET_STATE,
    KIND_TERMINATE,
    KIND_SHIFT_FRAME,
) = range(1, 8)
STATUS_OK, STATUS_BAD_INPUT, STATUS_LIFECYCLE, STATUS_VERSION = 0, 1, 2, 3
STATUS_STATE, STATUS_MALFORMED = 5, 6


class RequestHeader(ctypes.Structure):
    """docs/PROTOCOL.md section 3, 48 bytes."""

    _fields_ = [
        ("protocol_version", ctypes.c_uint32),
        ("kind", ctypes.c_uint32),
        ("step", ctypes.c_uint64),
        ("time", ctypes.c_double),
        ("offset", ctypes.c_uint64),
        ("total_len", ctypes.c_uint64),
        ("node_count", ctypes.c_uint32),
        ("triangle_count", ctypes.c_uint32),
    ]

    @staticmethod
    def type_name() -> str:
        return "flexswim::RequestHeader"


class ResponseHeader(ctypes.Structure):
    """docs/PROTOCOL.md section 3, 184 bytes."""

    _fields_ = [
        ("protocol_version", ctypes.c_uint32),
        ("kind", ctypes.c_uint32),
        ("status", ctypes.c_uint32),
        ("substeps", ctypes.c_uint32),
        ("step", ctypes.c_uint64),
        ("offset", ctypes.c_uint64),
        ("total_len", ctypes.c_uint64),
        ("compute_ns", ctypes.c_uint64),
        ("node_count", ctypes.c_uint32),
        ("triangle_count", ctypes.c_uint32),
        ("diagnostics", ctypes.c_double * 16),
    ]

    @staticmethod
    def type_name() -> str:
        return "flexswim::ResponseHeader"


class RigidPlate:
    """All nodes move as z = A0 cos(omega t); forces are read, not integrated."""

    def __init__(self, spec: dict):
        sw, act = spec["swimmer"], spec["actuation"]
        length, spacing = sw["length"], sw["node_spacing"]
        width = length / sw["aspect_ratio"]
        self.nx = round(length / spacing) + 1
        self.ny = round(width / spacing) + 1
        self.rest = [
            (i * length / (self.nx - 1), j * width / (self.ny - 1))
            for j in range(self.ny)
            for i in range(self.nx)
        ]
        self.amplitude = act["amplitude"]
        self.omega = 2.0 * math.pi / act["period"]
        self.substeps = spec["run"]["substeps"]
        self.steps = 0
        # The grid frame (ShiftFrame): velocity V, displacement `origin` at time `since`; the
        # motion is prescribed in the lab frame, so the grid sees p - X(t), v - V.
        self.frame = [0.0] * 7

    def displacement(self, t: float) -> list:
        v, o, since = self.frame[0:3], self.frame[3:6], self.frame[6]
        return [o[a] + v[a] * (t - since) for a in range(3)]

    def shift(self, dv: tuple) -> None:
        t = float(self.steps)
        o = self.displacement(t)
        v = [self.frame[a] + dv[a] for a in range(3)]
        self.frame = v + o + [t]

    def surface(self, t: float) -> list:
        z = self.amplitude * math.cos(self.omega * t)
        vz = -self.amplitude * self.omega * math.sin(self.omega * t)
        d, v = self.displacement(t), self.frame[0:3]
        out = []
        for x, y in self.rest:
            out += [x - d[0], y - d[1], z - d[2], -v[0], -v[1], vz - v[2]]
        return out

    def mesh(self) -> bytes:
        tris = []
        for j in range(self.ny - 1):
            for i in range(self.nx - 1):
                a = j * self.nx + i
                tris += [a, a + 1, a + self.nx + 1, a, a + self.nx + 1, a + self.nx]
        state = self.surface(0.0)  # the frame is the lab frame at set-up
        return struct.pack(f"<{len(tris)}I", *tris) + struct.pack(f"<{len(state)}d", *state)

    def triangle_count(self) -> int:
        return 2 * (self.nx - 1) * (self.ny - 1)

    def node_count(self) -> int:
        return self.nx * self.ny


def serve() -> None:
    prefix = os.environ["FLEXSWIM_SERVICE_PREFIX"]
    parent = os.getppid()
    iox2.set_log_level_from_env_or(iox2.LogLevel.Error)
    node = (
        iox2.NodeBuilder.new()
        .signal_handling_mode(iox2.SignalHandlingMode.Disabled)
        .create(iox2.ServiceType.Ipc)
    )
    rpc = (
        node.service_builder(iox2.ServiceName.new(prefix + "/rpc"))
        .request_response(iox2.Slice[ctypes.c_uint8], iox2.Slice[ctypes.c_uint8])
        .request_header(RequestHeader)
        .response_header(ResponseHeader)
        .open()
    )
    server = (
        rpc.server_builder()
        .initial_max_slice_len(65536)
        .allocation_strategy(iox2.AllocationStrategy.PowerOfTwo)
        .create()
    )
    listener = (
        node.service_builder(iox2.ServiceName.new(prefix + "/request")).event().open()
    ).listener_builder().create()
    notifier = (
        node.service_builder(iox2.ServiceName.new(prefix + "/response")).event().open()
    ).notifier_builder().create()
    waitset = (
        iox2.WaitSetBuilder.new()
        .signal_handling_mode(iox2.SignalHandlingMode.Disabled)
        .create(iox2.ServiceType.Ipc)
    )
    guard = waitset.attach_notification(listener)
    notifier.notify()  # ready

    plate = None
    state = "started"
    state_in = b""
    while True:
        waitset.wait_and_process_with_timeout(iox2.Duration.from_millis(500))
        listener.try_wait()
        while (request := server.receive()) is not None:
            started = time.perf_counter_ns()
            head = request.user_header().contents
            body = bytes(request.payload().as_memory_view())
            reply = ResponseHeader()
            reply.protocol_version = PROTOCOL_VERSION
            reply.kind = head.kind
            payload = b""
            try:
                if head.protocol_version != PROTOCOL_VERSION:
                    raise Failure(STATUS_VERSION, "version mismatch")
                if head.kind == KIND_INSTANTIATE and state == "started":
                    plate = RigidPlate(tomllib.loads(body.decode()))
                    state = "instantiated"
                elif head.kind == KIND_SET_UP and state == "instantiated":
                    if head.node_count != 0:
                        raise Failure(STATUS_BAD_INPUT, "the solid defines the mesh")
                    payload = plate.mesh()
                    reply.node_count = plate.node_count()
                    reply.triangle_count = plate.triangle_count()
                    reply.substeps = plate.substeps
                    state = "ready"
                elif head.kind == KIND_DO_STEP and state == "ready":
                    n = plate.node_count()
                    if len(body) != 24 * n:
                        raise Failure(STATUS_MALFORMED, f"expected {24 * n} bytes of forces")
                    forces = struct.unpack(f"<{3 * n}d", body)
                    t_end = head.time + 1.0
                    surface = plate.surface(t_end)
                    vz = surface[5]
                    fz = sum(forces[2::3])
                    payload = struct.pack(f"<{6 * n}d", *surface)
                    reply.step = head.step
                    reply.substeps = plate.substeps
                    reply.diagnostics[0] = -fz * vz
                    reply.diagnostics[3] = -fz
                    reply.diagnostics[4] = surface[2]
                    plate.steps += 1
                elif head.kind == KIND_SHIFT_FRAME and state == "ready":
                    if len(body) != 24:
                        raise Failure(STATUS_MALFORMED, "a frame shift is 3 doubles")
                    plate.shift(struct.unpack("<3d", body))
                elif head.kind == KIND_GET_STATE and state == "ready":
                    blob = struct.pack("<Q7d", plate.steps, *plate.frame)
                    payload = blob[head.offset :]
                    reply.offset = head.offset
                    reply.total_len = len(blob)
                elif head.kind == KIND_SET_STATE and state == "ready":
                    state_in = (b"" if head.offset == 0 else state_in) + body
                    if len(state_in) == head.total_len:
                        if head.total_len != 64:
                            raise Failure(STATUS_STATE, "the rigid plate's state is 64 bytes")
                        plate.steps, *plate.frame = struct.unpack("<Q7d", state_in)
                elif head.kind == KIND_TERMINATE and state != "terminated":
                    state = "terminated"
                else:
                    raise Failure(STATUS_LIFECYCLE, f"kind {head.kind} not allowed in {state}")
            except Failure as f:
                reply.status = f.status
                payload = f.message.encode()
            except (KeyError, ValueError, tomllib.TOMLDecodeError) as e:
                reply.status = STATUS_BAD_INPUT
                payload = f"rigid plate: {e}".encode()
            reply.compute_ns = time.perf_counter_ns() - started
            response = request.loan_slice_uninit(len(payload))
            if payload:
                ctypes.memmove(response.payload().as_ptr(), payload, len(payload))
            ctypes.memmove(response.user_header_ptr, ctypes.addressof(reply), ctypes.sizeof(reply))
            response.assume_init().send()
            notifier.notify()
        if state == "terminated":
            del guard
            return
        if os.getppid() != parent:
            sys.exit("rigid plate: the coordinator is gone")


class Failure(Exception):
    def __init__(self, status: int, message: str):
        super().__init__(message)
        self.status, self.message = status, message


if __name__ == "__main__":
    serve()
