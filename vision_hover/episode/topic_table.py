"""The topic table of docs/outputs.md ("MCAP, ROS bags and Rerun"), generated from the vision
channel declarations and :mod:`vision_hover.datasets.bag_topics` (never edited by hand).

    python -m vision_hover.episode.topic_table

prints the table; ``tests/test_bags.py`` fails when docs/outputs.md holds another one between
:data:`BEGIN` and :data:`END`.
"""

from __future__ import annotations

from vision_hover.datasets.bag_topics import topic_table
from vision_hover.episode.vision_channels import VISION_CHANNELS

BEGIN = "<!-- topic table: python -m vision_hover.episode.topic_table -->"
END = "<!-- end of topic table -->"


def render() -> str:
    """The markdown table: every vision channel's topic, then the composite topics."""
    rows = ["| topic | type | holds |", "|---|---|---|"]
    rows += [f"| `{topic}` | `{msgtype}` | {what} |"
             for topic, msgtype, what in topic_table({c.name: c for c in VISION_CHANNELS})]
    return "\n".join(rows) + "\n"


if __name__ == "__main__":
    print(render(), end="")
