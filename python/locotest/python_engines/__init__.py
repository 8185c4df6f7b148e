"""Engines written in Python, registered at run time (see docs/engines.md, "An engine in Python").

Nothing here is registered on import; call the module's ``register_*`` function::

    from locotest.python_engines.mujoco_python import register_mujoco_python
    register_mujoco_python()            # World("mujoco-python") from here on
"""
