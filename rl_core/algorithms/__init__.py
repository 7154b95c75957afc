"""One algorithm per file; each module registers its :class:`rl_core.core.protocol.Algorithm`.

Modules whose name starts with ``_`` hold what a family of algorithms shares.
"""
