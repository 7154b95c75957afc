"""One environment per file; each module registers its :class:`rl_core.protocol.Environment`."""
