"""A Foxglove WebSocket client (the `websockets` package, the protocol as published in
foxglove/ws-protocol), none of it Furrow code. Connects to a live view and prints JSON on stdout.

    live_client.py URL MODE SECONDS [SETS]

SETS (JSON, `[[name, value], ...]`): once 50 poses came (the run drives), subscribes to updates of
the parameters named, sets each in its own `setParameters` request (id `set<i>`) and asks for
every parameter (`getParameters`, id `all`); the answers and updates (no id) are in
`parameter_values` and the statuses (refusals) in `status`.

MODE:
- `read`: subscribes to every advertised channel, reads for SECONDS, and decodes every message
  with the schema the server advertised (protobuf FileDescriptorSet, base64), counting per
  topic the messages decoded, the gaps in `seq` and the fields of the first message;
- `rude`: once the run drives (50 poses came), sends what a broken client sends (text that is not JSON, an unknown op, a
  subscription to a channel that does not exist, twice the same subscription id, a binary
  frame of an unknown opcode, a flood of parameter requests) and collects the server's status
  answers, then keeps reading as `read`;
- `stall`: once the run drives, stops reading for SECONDS (the server's queue for it fills up), then
  reads until the server closes (the run ends; at most 30 s), counting what arrives: what the
  kernel's buffers held (up to 4 MiB of loopback send buffer) comes first, then the gap.
"""
import asyncio
import base64
import json
import socket
import struct
import sys
import time

import websockets
from google.protobuf import descriptor_pb2, descriptor_pool, message_factory
from google.protobuf.json_format import MessageToDict


def decoder(channel):
    fds = descriptor_pb2.FileDescriptorSet.FromString(base64.b64decode(channel["schema"]))
    pool = descriptor_pool.DescriptorPool()
    for f in fds.file:
        pool.Add(f)
    return message_factory.GetMessageClass(pool.FindMessageTypeByName(channel["schemaName"]))


async def main(url, mode, seconds, sets):
    out = {"channels": {}, "status": [], "server": None, "parameter_values": [],
           "capabilities": []}
    # The server starts with the run: try for 20 s.
    host, port = url.split("//")[1].split(":")
    for _ in range(200):
        try:
            socket.create_connection((host, int(port)), timeout=1).close()
            break
        except OSError:
            time.sleep(0.1)
    sock = None
    if mode == "stall":
        # A small receive window, so the kernel holds little for a client that stops
        # reading and the server's queue for it is what fills.
        sock = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
        sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 4096)
        sock.connect((host, int(port)))
    async with websockets.connect(
        url, subprotocols=["foxglove.sdk.v1", "foxglove.websocket.v1"], max_size=None,
        max_queue=None if mode != "stall" else 1, sock=sock,
    ) as ws:
        channels, by_sub = {}, {}

        async def handle(raw):
            if isinstance(raw, str):
                m = json.loads(raw)
                if m["op"] == "serverInfo":
                    out["server"] = m["name"]
                    out["capabilities"] = m.get("capabilities", [])
                elif m["op"] == "parameterValues":
                    out["parameter_values"].append(m)
                elif m["op"] == "advertise":
                    subs = []
                    for c in m["channels"]:
                        channels[c["id"]] = c
                        sid = len(by_sub) + 1
                        by_sub[sid] = (c, decoder(c))
                        subs.append({"id": sid, "channelId": c["id"]})
                        out["channels"].setdefault(
                            c["topic"],
                            {"encoding": c["encoding"], "schema": c["schemaName"],
                             "decoded": 0, "seq_gaps": 0, "last_seq": None},
                        )
                    await ws.send(json.dumps({"op": "subscribe", "subscriptions": subs}))
                elif m["op"] == "status":
                    out["status"].append({"level": m["level"], "message": m["message"]})
                return
            op = raw[0]
            if op != 1:
                return
            sid, _ts = struct.unpack_from("<IQ", raw, 1)
            channel, cls = by_sub[sid]
            msg = cls.FromString(raw[13:])
            e = out["channels"][channel["topic"]]
            e["decoded"] += 1
            d = MessageToDict(msg, preserving_proto_field_name=True)
            if "first" not in e:
                e["first"] = {k: v for k, v in d.items() if not isinstance(v, (dict, list))}
            seq = d.get("seq")
            if seq is not None:
                seq = int(seq)
                if e["last_seq"] is not None and seq > e["last_seq"] + 1:
                    e["seq_gaps"] += seq - e["last_seq"] - 1
                e["last_seq"] = seq

        async def read_for(t):
            end = time.monotonic() + t
            while True:
                left = end - time.monotonic()
                if left <= 0:
                    return
                try:
                    raw = await asyncio.wait_for(ws.recv(), left)
                except asyncio.TimeoutError:
                    return
                except websockets.ConnectionClosed:
                    # The run ended and its view with it.
                    out["closed_by_server"] = True
                    return
                await handle(raw)

        async def driving():
            """Reads until 50 poses came (the run drives, past its first period), at most
            10 s; the time it took."""
            start = time.monotonic()
            while out["channels"].get("/pose", {}).get("decoded", 0) < 50:
                if time.monotonic() - start > 10 or out.get("closed_by_server"):
                    break
                await read_for(0.05)
            return time.monotonic() - start

        if mode == "rude":
            await driving()
            await ws.send("this is not JSON")
            await ws.send(json.dumps({"op": "noSuchOp"}))
            await ws.send(json.dumps({"op": "subscribe", "subscriptions": [{"id": 9000, "channelId": 424242}]}))
            await ws.send(json.dumps({"op": "subscribe", "subscriptions": [{"id": 1, "channelId": next(iter(channels))}]}))
            await ws.send(b"\xfe\x00\x01garbage")
            for i in range(500):
                await ws.send(json.dumps({"op": "getParameters", "parameterNames": ["x"], "id": str(i)}))
                await ws.send(json.dumps({"op": "setParameters", "parameters": [{"name": "x", "value": i}]}))
            await read_for(seconds)
        elif mode == "stall":
            await driving()
            # Nothing read for `seconds`: the TCP buffers and the server's queue fill up.
            time.sleep(seconds)
            await read_for(30.0)
        else:
            if sets:
                seconds -= await driving()
                # Told of each change once the controller applied it (no request id).
                await ws.send(json.dumps({"op": "subscribeParameterUpdates",
                                          "parameterNames": sorted({n for n, _ in sets})}))
                for i, (name, value) in enumerate(sets):
                    await ws.send(json.dumps({"op": "setParameters", "id": f"set{i}",
                                              "parameters": [{"name": name, "value": value}]}))
                    await read_for(0.2)
                await ws.send(json.dumps({"op": "getParameters", "parameterNames": [], "id": "all"}))
                await read_for(max(seconds - 0.2 * len(sets), 0.5))
            else:
                await read_for(seconds)
    json.dump(out, sys.stdout)


if __name__ == "__main__":
    sets = json.loads(sys.argv[4]) if len(sys.argv) > 4 and sys.argv[4] else []
    asyncio.run(main(sys.argv[1], sys.argv[2], float(sys.argv[3]), sets))
