"""An independent reader of flight.mcap: the PyPI `mcap` package, not eddy's code.

python read_flight.py FLIGHT.mcap [TIMESERIES.csv] prints one JSON object: per topic its
schema (name, encoding), message encoding and message count; how many messages did not
decode as JSON or lack a field their schema requires; the metadata records' names; and,
given timeseries.csv, how many telemetry messages and rows there are and how many values
differ between them (a message's field against the row's column of the same name).
"""

import csv
import json
import sys

from mcap.reader import make_reader


def main(flight, timeseries=None):
    with open(flight, "rb") as f:
        reader = make_reader(f)
        summary = reader.get_summary()
        topics = {}
        required = {}
        for channel in summary.channels.values():
            schema = summary.schemas.get(channel.schema_id)
            topics[channel.topic] = {
                "schema": schema.name if schema else None,
                "schema_encoding": schema.encoding if schema else None,
                "message_encoding": channel.message_encoding,
                "messages": 0,
            }
            if schema and schema.encoding == "jsonschema":
                required[channel.topic] = json.loads(schema.data).get("required", [])
        undecoded = 0
        telemetry = []
        for _schema, channel, message in reader.iter_messages(log_time_order=False):
            topics[channel.topic]["messages"] += 1
            try:
                value = json.loads(message.data)
            except ValueError:
                undecoded += 1
                continue
            if not isinstance(value, dict) or any(k not in value for k in required.get(channel.topic, [])):
                undecoded += 1
            if channel.topic == "/eddy/telemetry":
                telemetry.append(value)
        metadata = sorted(m.name for m in reader.iter_metadata())
    out = {"topics": topics, "undecoded": undecoded, "metadata": metadata}
    if timeseries:
        with open(timeseries, newline="") as f:
            rows = list(csv.DictReader(f))
        differ = sum(
            1
            for row, message in zip(rows, telemetry)
            for column, text in row.items()
            if message.get(column) != float(text)
        )
        out.update({"telemetry_rows": len(telemetry), "csv_rows": len(rows), "telemetry_differ": differ})
    print(json.dumps(out))


if __name__ == "__main__":
    main(*sys.argv[1:])
