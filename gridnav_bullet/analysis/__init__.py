"""Figures and statistics read from run logs and sweep results: summaries, plots, animations and tables.

Nothing below the command line imports this package: the stack, the components and the simulator never
draw.
"""
