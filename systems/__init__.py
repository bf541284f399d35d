"""The paper's algorithms as wired block diagrams."""
__version__ = "0.1.0"
