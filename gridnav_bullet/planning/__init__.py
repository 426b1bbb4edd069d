"""Planners (interfaces.Planner): ``lattice`` (the paper's lattice A* with precision factors and node
inflation) and ``grid_astar`` (8-connected A* under the same clearance rule, the baseline).
"""
