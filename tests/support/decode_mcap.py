"""Decodes every message of an MCAP log with the third-party Python `mcap` reader and its
protobuf support (the schemas embedded in the file), as a user without Furrow would, and prints
{"messages": n, "seconds": s} as JSON: the time of reading and decoding alone, after start-up.
The baseline `furrow bench analysis` compares `furrow report` with.
"""
import json
import sys
import time

from mcap.reader import make_reader
from mcap_protobuf.decoder import DecoderFactory


def main(path):
    t0 = time.perf_counter()
    n = 0
    with open(path, "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        for _schema, _channel, _message, _decoded in reader.iter_decoded_messages():
            n += 1
    print(json.dumps({"messages": n, "seconds": time.perf_counter() - t0}))


if __name__ == "__main__":
    main(sys.argv[1])
