"""Prints what an MCAP file holds, independent of how it is chunked: the header, every schema
and channel, every message (channel topic, sequence, log and publish time, payload) in log-time
order, every metadata record and the statistics' message counts. Two logs with the same output
hold the same records; used by tests/same_outputs.sh for logs whose chunk boundaries depend on
wall time (the logger closes a chunk at least every second).
"""
import hashlib
import sys

from mcap.reader import make_reader


def main(path):
    with open(path, "rb") as f:
        reader = make_reader(f)
        h = reader.get_header()
        print("header", h.profile, h.library)
        summary = reader.get_summary()
        for sid in sorted(summary.schemas):
            s = summary.schemas[sid]
            print("schema", s.id, s.name, s.encoding, hashlib.sha256(s.data).hexdigest())
        for cid in sorted(summary.channels):
            c = summary.channels[cid]
            print("channel", c.id, c.topic, c.schema_id, c.message_encoding, sorted(c.metadata.items()))
        st = summary.statistics
        print("stats", st.message_count, st.schema_count, st.channel_count, st.metadata_count,
              st.message_start_time, st.message_end_time, sorted(st.channel_message_counts.items()))
        for schema, channel, m in reader.iter_messages(log_time_order=True):
            print("msg", channel.topic, m.sequence, m.log_time, m.publish_time,
                  hashlib.sha256(m.data).hexdigest())
        for md in reader.iter_metadata():
            print("metadata", md.name, sorted(md.metadata.items()))


if __name__ == "__main__":
    main(sys.argv[1])
