"""Planning stable pushed transport (issues 4, 8): SE(2) kinematics, collision, OMPL, steering,
shortening, lower bounds, trajectories.

Only :mod:`stable_transport.planners.ompl_adapter` imports ``ompl``;
:mod:`stable_transport.planners.fastgeom` holds the compiled
(numba) kernels of the inner loop; the other modules use numpy and shapely.
The command-line entry is :func:`stable_transport.planners.report.run_plan_cli`.
"""
