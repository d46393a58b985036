"""Evaluation: observer estimates against ground truth, beside the per-frame PnP and gyro-only
baselines; numbers (metrics.json), plots and a one-page report. The only place besides the
truth-fed controllers that reads ground truth."""
