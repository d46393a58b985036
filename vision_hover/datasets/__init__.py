"""Datasets: record episodes in the EuRoC/ASL layout (plus what the vision loop needs), read
them back crash-tolerantly, and replay them through the onboard pipeline (datasets/README.md)."""
