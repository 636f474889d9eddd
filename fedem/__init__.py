"""fedem: resolved CFD-DEM of rocks and granular masses falling into water, on FEniCSx.

Modules by concern: mesh (gmsh domains), fluid (IPCS and monolithic Navier-Stokes),
vof (the water fraction), dem (clumps and contacts), coupling (projection, penalty,
forces), io (fields, bodies, time series, checkpoints), viz (pictures and charts);
scene (TOML scenes) and simulation (the run loop) join them. See ../shared/DESIGN.md.

From Python, the scene and the run loop are at the top level::

    import fedem
    scene = fedem.Scene.from_toml("demos/scenes/landslide.toml")
    result = fedem.Simulation(scene, "out/landslide").run()   # or fedem.run(path)
"""

__version__ = "0.1.0"

# imported on first use, so that `import fedem` stays light (no DOLFINx, no numba)
_LAZY = {"Scene": "scene", "SceneError": "scene", "Simulation": "simulation",
         "RunStopped": "simulation", "run": "simulation"}
__all__ = list(_LAZY)


def __getattr__(name):
    if name in _LAZY:
        import importlib

        return getattr(importlib.import_module(f".{_LAZY[name]}", __name__), name)
    raise AttributeError(f"module 'fedem' has no attribute {name!r}")
