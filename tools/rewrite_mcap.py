#!/usr/bin/env python3
"""Rewrites an MCAP log with the official Python `mcap` writer: every message in log-time
order (a different chunking and message order than graspmap writes), the same schemas,
channels, sequences, metadata and attachments. CI then checks `graspmap replay --verify`
accepts the rewritten log, i.e. verification compares each channel's messages, not file order.
Usage: rewrite_mcap.py IN.mcap OUT.mcap   (needs: pip install mcap)"""
import sys

from mcap.reader import make_reader
from mcap.writer import Writer


def main(src, dst):
    with open(src, "rb") as f, open(dst, "wb") as out:
        reader = make_reader(f)
        summary = reader.get_summary()
        w = Writer(out, chunk_size=4096)
        w.start(profile="", library="rewrite_mcap.py")
        schema_ids, channel_ids = {}, {}
        for sid, s in sorted(summary.schemas.items()):
            schema_ids[sid] = w.register_schema(name=s.name, encoding=s.encoding, data=s.data)
        for cid, c in sorted(summary.channels.items()):
            channel_ids[cid] = w.register_channel(
                topic=c.topic,
                message_encoding=c.message_encoding,
                schema_id=schema_ids.get(c.schema_id, 0),
                metadata=dict(c.metadata),
            )
        for _, channel, m in reader.iter_messages(log_time_order=True):
            w.add_message(
                channel_id=channel_ids[channel.id],
                log_time=m.log_time,
                data=m.data,
                publish_time=m.publish_time,
                sequence=m.sequence,
            )
        for md in reader.iter_metadata():
            w.add_metadata(md.name, dict(md.metadata))
        for a in reader.iter_attachments():
            w.add_attachment(
                create_time=a.create_time, log_time=a.log_time, name=a.name,
                media_type=a.media_type, data=a.data,
            )
        w.finish()


if __name__ == "__main__":
    if len(sys.argv) != 3:
        raise SystemExit(__doc__)
    main(sys.argv[1], sys.argv[2])
