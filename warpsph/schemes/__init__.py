"""Pressure schemes on the shared core, each a class that meets
:class:`warpsph.core.interfaces.Scheme`, found by ``physics.solver`` in
:data:`warpsph.registry.SCHEMES`. A third scheme (IISPH, PBF, …) is a module with such a class and
an entry in the registry (with its default boundary model, and any it cannot pair with).
"""
