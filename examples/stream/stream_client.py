#!/usr/bin/env python3
"""Reads ocelli's live stream (the JSON endpoint) and prints every frame set's markers
and bodies, or writes the markers as the first 8 columns of tracks.csv.

    python3 stream_client.py tcp://127.0.0.1:7202
    python3 stream_client.py tcp://127.0.0.1:7202 --csv live.csv --idle 2

Needs only Debian's python3-zmq. For a CURVE stream give this subscriber's key pair
(`ocelli keys --name viewer`, its .pub on the main's stream.allowed_keys) and the main's
public key: --key viewer.key --server-key main.pub. docs/stream.md has the fields.
"""
import argparse
import json
import re
import sys
import time

import zmq


def read_key(path, which):
    """The Z85 key `which` ('public-key' or 'secret-key') of an ocelli .key/.pub file."""
    with open(path) as f:
        m = re.search(which + r'\s*=\s*"([^"]{40})"', f.read())
    if not m:
        sys.exit(f"{path}: no {which}")
    return m.group(1).encode()


def main():
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("endpoint", help="the main's JSON stream, tcp://HOST:PORT")
    p.add_argument("--csv", help="write frame,time_s,id,x_mm,y_mm,z_mm,n_cameras,residual_px")
    p.add_argument("--frames", type=int, default=0, help="stop after this many frame sets")
    p.add_argument("--idle", type=float, default=0,
                   help="stop when nothing came for this many seconds after the first")
    p.add_argument("--key", help="CURVE: this subscriber's .key file")
    p.add_argument("--server-key", help="CURVE: the main's .pub file")
    p.add_argument("--quiet", action="store_true", help="print nothing per frame set")
    a = p.parse_args()

    sock = zmq.Context.instance().socket(zmq.SUB)
    if a.key or a.server_key:
        sock.curve_publickey = read_key(a.key, "public-key")
        sock.curve_secretkey = read_key(a.key, "secret-key")
        sock.curve_serverkey = read_key(a.server_key, "public-key")
    sock.setsockopt(zmq.SUBSCRIBE, b"")
    sock.connect(a.endpoint)

    out = open(a.csv, "w") if a.csv else None
    if out:
        out.write("frame,time_s,id,x_mm,y_mm,z_mm,n_cameras,residual_px\n")
    received, last = 0, None
    try:
        while True:
            if sock.poll(100) == 0:
                if a.idle and last is not None and time.monotonic() - last > a.idle:
                    break
                continue
            frame = json.loads(sock.recv())
            received, last = received + 1, time.monotonic()
            for m in frame["markers"]:
                if m["predicted"]:
                    continue  # tracks.csv has only the markers seen in the frame set
                x, y, z = m["position_mm"]
                if out:
                    out.write(f'{frame["frame"]},{frame["time_s"]!r},{m["id"]},{x!r},{y!r},{z!r},'
                              f'{m["n_cameras"]},{m["residual_px"]!r}\n')
            if not a.quiet:
                markers = " ".join(f'{m["id"]}:({m["position_mm"][0]:.2f}, '
                                   f'{m["position_mm"][1]:.2f}, {m["position_mm"][2]:.2f})'
                                   for m in frame["markers"])
                bodies = " ".join(f'{b["name"]}:({b["position_mm"][0]:.2f}, '
                                  f'{b["position_mm"][1]:.2f}, {b["position_mm"][2]:.2f})'
                                  for b in frame["bodies"])
                print(f'frame {frame["frame"]} t={frame["time_s"]:.3f}s {markers} {bodies}',
                      flush=True)
            if a.frames and received >= a.frames:
                break
    except KeyboardInterrupt:
        pass
    if out:
        out.close()
    print(f"{received} frame sets", file=sys.stderr)


if __name__ == "__main__":
    main()
