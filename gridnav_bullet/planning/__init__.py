"""Planners: ``grid_astar`` (8-connected A* on the inflated grid, a baseline) and ``lattice`` (the paper's
lattice A* with precision factors and node inflation). Both satisfy :class:`gridnav_bullet.interfaces.Planner`.
"""
