"""One environment per file; each registers its :class:`rl_core.core.protocol.Environment`."""
