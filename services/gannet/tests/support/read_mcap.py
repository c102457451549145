"""An independent reader of a gannet recording, for tests/record.rs: the Python `mcap`
package (https://pypi.org/project/mcap/) reads the file; each channel is decoded here
without gannet's code. Prints one JSON object: per channel its schema, encoding and count,
the wire channels' schema versions, and the image sizes seen."""

import json
import sys

from mcap.reader import make_reader


def varint(b, i):
    """A LEB128 varint (postcard's and protobuf's) at b[i:]: (value, next index)."""
    v, shift = 0, 0
    while True:
        c = b[i]
        i += 1
        v |= (c & 0x7F) << shift
        if c < 0x80:
            return v, i
        shift += 7


def protobuf_fields(b):
    """The top-level fields of a protobuf message: {tag: [values]} (bytes for
    length-delimited fields, ints for varints and fixed32)."""
    out, i = {}, 0
    while i < len(b):
        key, i = varint(b, i)
        tag, wire = key >> 3, key & 7
        if wire == 0:
            v, i = varint(b, i)
        elif wire == 1:
            v, i = int.from_bytes(b[i : i + 8], "little"), i + 8
        elif wire == 2:
            n, i = varint(b, i)
            v, i = b[i : i + n], i + n
        elif wire == 5:
            v, i = int.from_bytes(b[i : i + 4], "little"), i + 4
        else:
            raise ValueError(f"wire type {wire}")
        out.setdefault(tag, []).append(v)
    return out


def main(path):
    channels = {}
    with open(path, "rb") as f:
        reader = make_reader(f)
        profile = reader.get_header().profile
        meta = {m.name: dict(m.metadata) for m in reader.iter_metadata()}
        for schema, channel, message in reader.iter_messages(log_time_order=False):
            c = channels.setdefault(
                channel.topic,
                {
                    "schema": schema.name if schema else None,
                    "encoding": channel.message_encoding,
                    "count": 0,
                    "versions": [],
                    "images": [],
                },
            )
            c["count"] += 1
            data = message.data
            if channel.message_encoding == "postcard":
                # Every gannet message opens with its header: schema version, seq, stamp.
                version, _ = varint(data, 0)
                if version not in c["versions"]:
                    c["versions"].append(version)
            elif channel.message_encoding == "json":
                json.loads(data)
            elif schema and schema.name == "foxglove.RawImage":
                # width (2), height (3), encoding (4), step (5), data (6)
                fields = protobuf_fields(data)
                w, h = fields[2][0], fields[3][0]
                step, pixels = fields[5][0], fields[6][0]
                assert fields[4][0] == b"mono8", fields[4]
                assert len(pixels) == step * h, (len(pixels), step, h)
                if [w, h] not in c["images"]:
                    c["images"].append([w, h])
            elif channel.message_encoding == "protobuf":
                protobuf_fields(data)
    print(json.dumps({"profile": profile, "metadata": meta, "channels": channels}))


if __name__ == "__main__":
    main(sys.argv[1])
