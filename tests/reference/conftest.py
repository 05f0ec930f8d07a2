"""Shared set-up of the pymdp reference checks.

JAX runs in float32 unless ``JAX_ENABLE_X64`` is set before it is imported, and the checks compare to
1e-8, so the variable is set here, at collection, before any test module can import JAX. JAX and the
JAX pymdp modules are imported once, by the session fixture :func:`pymdp_jax` (a few seconds). The
random models are in :mod:`reference_models`.
"""

import os

os.environ["JAX_ENABLE_X64"] = "1"

import types  # noqa: E402

import pytest  # noqa: E402


@pytest.fixture(scope="session")
def pymdp_jax():
    """The JAX pymdp modules, imported once per session, with float64 checked."""
    import jax

    jax.config.update("jax_enable_x64", True)
    import jax.numpy as jnp
    from pymdp import agent, algos, control, inference, learning, maths

    if jnp.zeros(1).dtype != jnp.float64:
        pytest.fail("JAX is not in float64: JAX_ENABLE_X64 was not set before JAX was imported")
    return types.SimpleNamespace(
        jax=jax, jnp=jnp, agent=agent, algos=algos, control=control, inference=inference, learning=learning, maths=maths
    )
