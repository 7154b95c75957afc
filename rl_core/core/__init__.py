"""The core every family and environment builds on: the protocol and registry, snapshots, the
tabular MDP, and the formatting of an update's terms."""
