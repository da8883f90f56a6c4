"""The kinetostatic core: one set of kernels for statics, workspaces, trajectories, IK.

- :mod:`.status`: :class:`~.status.Status`, the one status code of every pose verdict
  (integers in arrays, labels in results and JSON);
- :mod:`.tolerances`: every tolerance, with its reason, and the singularity criterion;
- :mod:`.geometry` (compiled) and :mod:`.reference` (NumPy): branch and unit vectors,
  Jacobian rows and wrench matrices, the only place they are assembled;
- :mod:`.linalg`: the small dense factorisations used inside parallel loops (QR of W^T,
  condition number, solves, LU); :mod:`.lanes`: their lane-parallel twins (64 poses at a
  time) and the lane-wise wrench assembly, for the workspace kernels;
- :mod:`.solve`: the per-pose tension solve of each method (:func:`~.solve.solve_one`
  dispatches among them) and :func:`~.solve.finish_pose`, the verdicts that follow it;
  :mod:`.batch`: one batch kernel per method over precomputed wrench matrices, so that a
  command compiles only the method it uses, and the thread split of sequential kernels;
- :mod:`.qp`: the exact minimum-norm tensions within limits (Goldfarb-Idnani dual active
  set); :mod:`.lp`: the LP distributions (minimum 1-norm, minimum inf-norm, maximum margin)
  by a bounded simplex with a 2-norm tie-break;
- :mod:`.tensions`, :mod:`.ik`: the batched kernels of :func:`cablekit.solve_tensions` and
  :func:`cablekit.inverse_kinematics`.

Each kernel has a NumPy reference in the public module that calls it; the test suite checks
the two against each other on random inputs. Kernels are compiled on first use and cached on
disk (``cache=True``), so importing :mod:`cablekit` stays light. The kernels that the
library's functions call are sequential and release the GIL (``nogil``); callers spread
slices of a batch over threads (:func:`~.batch.run_threads`), which compiles several times
faster than ``parallel=True`` (kept only by the QP and LP batch kernels of the benchmarks).
"""
