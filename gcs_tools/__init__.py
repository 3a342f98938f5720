"""Command-line ground-station tools built on pymavlink: fly, watch, demo, plots."""
