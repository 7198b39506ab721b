"""The batched simulator core: episode set-up, physics and task, composed by
:class:`~auv_formation_env.core.world.BatchedWorld`.

The worlds of a batch are independent: each has its own episode seed, drawn conditions, graph,
clock and end, and world w of a batch behaves, bit for bit, as the same episode run alone.
"""
