"""The ARNN controller (Vu Thi Yen 2022) and its baselines, symbolic (CasADi) and as FMU specs.

Public API
----------
``controller.fmu_spec``
    ``arnn_spec(n, m, params)``, ``rbfnn_spec(n, m, params)``,
    ``backstepping_spec(arm, params)``, ``pd_spec(n, params)``,
    ``controller_spec(model_identifier, n, params)``: :class:`fmu_src.spec.ModelSpec`
    objects for the packager (model identifiers ``ARNNController``,
    ``RBFNNController``, ``BacksteppingController``, ``PDController``).
``controller.parameters``
    ``parameter_values(controller, n, m, **changes)`` (FMU name -> value),
    ``ParameterSet``, the parameter tables, ``xi_from_weight_bounds``.
``controller.arnn``, ``controller.rbfnn``, ``controller.backstepping``, ``controller.pd``
    The laws on SX symbols and their ``*_functions`` builders.
``controller.techniques``, ``controller.servo``
    The servo-rate techniques of the ARNN law (command filter, smooth projection,
    saturation with conditional adaptation; off by default) and
    ``servo_parameters(h, tau_max, ...)``, their design for a sampling period.
``controller.reference``
    Plain numpy references of the four laws and the runtime's held-input RK4 step.

Importing the package imports nothing else (no CasADi, no model built).
See the README, section "The controllers", for the equations, the readings of the
printed text and the parameter table.
"""
