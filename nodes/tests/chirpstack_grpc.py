"""A local gRPC server built from chirpstack-api's DeviceService definition, for the adapter's tests.

It keeps devices in memory and answers as ChirpStack does: UNAUTHENTICATED without
the right bearer token, ALREADY_EXISTS, NOT_FOUND, INVALID_ARGUMENT.
"""

from __future__ import annotations

from concurrent import futures

import grpc
from chirpstack_api import api
from google.protobuf import empty_pb2


class DeviceService(api.DeviceServiceServicer):
    def __init__(self, token: str):
        self.token = token
        self.devices: dict[str, api.Device] = {}
        self.keys: dict[str, api.DeviceKeys] = {}
        self.calls: list[str] = []
        self.refuse_keys = False

    def _authorise(self, context, method):
        self.calls.append(method)
        metadata = dict(context.invocation_metadata())
        if metadata.get("authorization") != f"Bearer {self.token}":
            context.abort(grpc.StatusCode.UNAUTHENTICATED, "authentication failed: invalid token")

    def Create(self, request, context):
        self._authorise(context, "Create")
        device = request.device
        if not device.device_profile_id or not device.application_id:
            context.abort(grpc.StatusCode.INVALID_ARGUMENT, "device_profile_id and application_id are required")
        if device.dev_eui in self.devices:
            context.abort(grpc.StatusCode.ALREADY_EXISTS, "Object already exists")
        self.devices[device.dev_eui] = device
        return empty_pb2.Empty()

    def CreateKeys(self, request, context):
        self._authorise(context, "CreateKeys")
        keys = request.device_keys
        if keys.dev_eui not in self.devices:
            context.abort(grpc.StatusCode.NOT_FOUND, "Object does not exist")
        if self.refuse_keys or len(keys.nwk_key) != 32:
            context.abort(grpc.StatusCode.INVALID_ARGUMENT, "invalid nwk_key")
        self.keys[keys.dev_eui] = keys
        return empty_pb2.Empty()

    def Delete(self, request, context):
        self._authorise(context, "Delete")
        if self.devices.pop(request.dev_eui, None) is None:
            context.abort(grpc.StatusCode.NOT_FOUND, "Object does not exist")
        self.keys.pop(request.dev_eui, None)
        return empty_pb2.Empty()

    def Get(self, request, context):
        self._authorise(context, "Get")
        device = self.devices.get(request.dev_eui)
        if device is None:
            context.abort(grpc.StatusCode.NOT_FOUND, "Object does not exist")
        return api.GetDeviceResponse(device=device)


def serve(service: DeviceService) -> tuple[grpc.Server, int]:
    server = grpc.server(futures.ThreadPoolExecutor(max_workers=4))
    api.add_DeviceServiceServicer_to_server(service, server)
    port = server.add_insecure_port("127.0.0.1:0")
    server.start()
    return server, port
