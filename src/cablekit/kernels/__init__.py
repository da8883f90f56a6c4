"""Compiled (Numba) kernels behind the batched core functions.

Each kernel has a NumPy reference in the public module that calls it
(:func:`cablekit.inverse_kinematics`, :func:`cablekit.solve_tensions`); the test suite
checks the two against each other on random inputs. Kernels are compiled on first use and
cached on disk (``cache=True``), so importing :mod:`cablekit` stays light.
"""
