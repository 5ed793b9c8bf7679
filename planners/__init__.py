"""Planning stable pushed transport (issue 4): SE(2) kinematics, collision, OMPL, trajectories.

Only :mod:`planners.ompl_adapter` imports ``ompl``; the other modules use numpy and shapely.
The command-line entry is :func:`planners.plan.run_plan_cli`.
"""
