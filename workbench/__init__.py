"""workbench: the MSRnet coffee-maker study as runnable software."""
__version__ = "0.1.0"
