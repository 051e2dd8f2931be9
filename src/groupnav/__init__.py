"""groupnav: socially compliant robot navigation by following social groups."""

__version__ = "0.1.0"
