"""The ARNN controller (Vu Thi Yen 2022) and its baselines, symbolic (CasADi) and as FMU specs.

Public API
----------
``controller.fmu_spec``
    ``arnn_spec(n, m, params, servo, arm)``, ``rbfnn_spec(n, m, params, order, arm)``,
    ``backstepping_spec(arm, params, servo)``, ``pd_spec(n, params, servo, arm)``,
    ``controller_spec(model_identifier, n, params, arm)``: :class:`fmu_src.spec.ModelSpec`
    objects for the packager (model identifiers ``ARNNController``,
    ``RBFNNController``, ``BacksteppingController``, ``PDController`` and the servo
    variants); ``arm`` (a ``plant.SerialChain`` or a derived model) gives ``n`` and the
    backstepping's model.
``controller.parameters``
    ``parameter_values(controller, n, m, **changes)`` (FMU name -> value),
    ``ParameterSet``, the parameter tables, ``xi_from_weight_bounds``.
``controller.arnn``, ``controller.rbfnn``, ``controller.backstepping``, ``controller.pd``
    The laws on SX symbols and their ``*_functions`` builders.
``controller.techniques``, ``controller.servo``
    The servo-rate techniques of the ARNN law (command filter, smooth projection,
    saturation with conditional adaptation; off by default) and
    ``servo_parameters(h, tau_max, arm, controller, margin, n, m, trajectory, joint_scaling)``,
    their design for a sampling period (``joint_scaling=True``: a 6- or 7-axis arm).
``controller.trajectory``, ``controller.robot_tracking``
    ``within_limits(chain)``: a reference inside every joint's limits, as ``traj_*`` values;
    ``tracking_scenario(arm, h)``: the robot scenario as data (reference, designs, payload event).
``controller.reference``
    Plain numpy references of the four laws and the runtime's held-input RK4 step.

Importing the package imports nothing else (no CasADi, no model built).
See the README, section "The controllers", for the equations, the readings of the
printed text and the parameter table.
"""
