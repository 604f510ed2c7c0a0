"""Reads a Furrow MCAP log with the third-party Python `mcap` package and its protobuf support,
without any Furrow code, and prints what it found as JSON on stdout:

{"profile": ..., "library": ..., "metadata": {name: {key: len(value)}},
 "channels": {topic: {"schema": name, "encoding": ..., "count": n, "first": {field: value}}}}

`first` is the first message decoded through the schema embedded in the file (protobuf
descriptors), with its scalar fields only. Used by tests/log_third_party.rs.
"""
import json
import sys

from mcap.reader import make_reader
from mcap_protobuf.decoder import DecoderFactory
from google.protobuf.json_format import MessageToDict


def main(path):
    out = {"channels": {}, "metadata": {}}
    with open(path, "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        header = reader.get_header()
        out["profile"] = header.profile
        out["library"] = header.library
        for schema, channel, message, decoded in reader.iter_decoded_messages():
            entry = out["channels"].setdefault(
                channel.topic,
                {"schema": schema.name, "encoding": channel.message_encoding, "count": 0},
            )
            entry["count"] += 1
            if "first" not in entry:
                d = MessageToDict(decoded, preserving_proto_field_name=True)
                entry["first"] = {k: v for k, v in d.items() if not isinstance(v, (dict, list))}
                entry["first_log_time"] = message.log_time
        for m in reader.iter_metadata():
            out["metadata"][m.name] = {k: len(v) for k, v in m.metadata.items()}
        summary = reader.get_summary()
        out["has_summary"] = summary is not None and summary.statistics is not None
        if out["has_summary"]:
            out["message_count"] = summary.statistics.message_count
    json.dump(out, sys.stdout, sort_keys=True)


if __name__ == "__main__":
    main(sys.argv[1])
