"""Recover a bag whose recorder was killed: copy every readable message into a new, well-formed bag.

    python -m pm5dof_bag.recover BAG_FOLDER_OR_MCAP NEW_FOLDER

The recorder writes small chunks, so a recorder killed mid-run (SIGKILL, power loss) leaves an MCAP file
without its summary and at most one torn chunk at the end. This reads the file as a stream up to the last
complete record and writes a new bag (rosbag2 layout, summary, metadata.yaml), marked incomplete and
``recovered_from`` the old path. The old bag is left as it is.
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

import yaml
from mcap.exceptions import McapError
from mcap.reader import NonSeekingReader

from .reader import BagError, _mcap_file
from .writer import BagWriter, check_new_folder


def recover(source, destination) -> tuple[int, str | None]:
    """Copy what is readable; return (messages copied, the problem that ended the read, if any). BagError, and
    nothing written, when not one message is readable (not an MCAP file, or damaged from its start)."""
    mcap_path, metadata = _mcap_file(Path(source))
    info = metadata.get("rosbag2_bagfile_information", {}) if isinstance(metadata, dict) else {}
    destination = Path(destination)
    check_new_folder(destination)  # before the read: a folder in use is said first, whatever the bag holds
    writer = None
    copied, problem = 0, None
    with open(mcap_path, "rb") as stream:
        try:
            reader = NonSeekingReader(stream, validate_crcs=True)
            for schema, channel, message in reader.iter_messages(log_time_order=False):
                if writer is None:  # the first readable message: only now is there a bag to write
                    writer = BagWriter(destination)
                    writer.custom_data.update({k: str(v) for k, v in (info.get("custom_data") or {}).items()})
                    writer.custom_data["recovered_from"] = str(mcap_path)
                if channel.topic not in writer.topics:
                    qos = yaml.safe_load(channel.metadata.get("offered_qos_profiles", "") or "[]") or []
                    writer.add_topic(channel.topic, schema.name, qos)
                writer.write(channel.topic, message.data, message.log_time, message.publish_time)
                copied += 1
        except (McapError, EOFError, ValueError, OSError) as exc:
            problem = f"{type(exc).__name__}: {exc}"
    if writer is None:
        raise BagError(f"{mcap_path}: not one message is readable ({problem or 'the file holds none'}); nothing "
                       f"was written")
    writer.custom_data["status"] = writer.custom_data.get("status", "unknown") + "; recovered"
    writer.close(complete=False)
    return copied, problem


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(prog="python -m pm5dof_bag.recover", description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("bag", type=Path, help="the damaged bag folder or .mcap file")
    parser.add_argument("destination", type=Path, help="folder of the new bag (must not exist or be empty)")
    args = parser.parse_args(argv)
    try:
        copied, problem = recover(args.bag, args.destination)
    except (BagError, FileExistsError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    print(f"recovered {copied} messages into {args.destination}"
          + (f"; the read stopped at: {problem}" if problem else "; the file was complete"))
    return 0


if __name__ == "__main__":
    sys.exit(main())
