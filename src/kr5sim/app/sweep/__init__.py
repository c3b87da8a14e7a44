"""Sweeps: one TOML spec of paths, methods and axes expanded into many `kr5sim.run` calls."""
