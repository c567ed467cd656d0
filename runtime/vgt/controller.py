"""Python side of runtime/c/vgt_track.c: a controller's per-cycle code (tracking step, trajectory, FK)."""
from __future__ import annotations

import numpy as np


class Native:
    """The runtime C of runtime/c/vgt_track.c (tracking step, trajectory, forward kinematics) for one model."""

    STATUS = {0: "converged", 3: "invalid input", 5: "not converged", 4: "model evaluation failed",
              6: "singular Jacobian (branch point)"}   # mg_status.h

    def __init__(self, m):
        from .. import native
        self.ffi, self.lib, self.m = native.ffi, native.lib(), m
        f = self.ffi.new("mg_vgt_model *")
        f.constraint_residual = self.ffi.cast("mg_vgt_constraint_fn", m.fnptr("constraint_residual"))
        f.fk_residual = self.ffi.cast("mg_vgt_fk_fn", m.fnptr("fk_residual"))
        f.actuator_lengths = self.ffi.cast("mg_vgt_lengths_fn", m.fnptr("actuator_lengths"))
        self.model = f
        self._rep = self.ffi.new("mg_vgt_report *")

    def _buf(self, a):
        return self.ffi.from_buffer("double[]", a)

    def track_step(self, pose, angles, max_iter=20, tol=1e-11):
        """(angles, lengths, report dict) of this cycle's pose, starting from the previous angles."""
        pose = np.ascontiguousarray(pose, dtype=float).reshape(16)
        q = np.array(angles, dtype=float).reshape(6)
        lengths = np.empty(6)
        self.lib.mg_vgt_track_step(self.model, self._buf(pose), self._buf(q), self._buf(lengths),
                                   max_iter, tol, self._rep)
        return q, lengths, self._report(self._rep)

    def track(self, poses, angles_start, max_iter=20, tol=1e-11):
        """Angles (n, 6), lengths (n, 6) and per-step status (n,) along a pose trajectory (n, 4, 4)."""
        poses = np.ascontiguousarray(poses, dtype=float).reshape(-1, 16)
        n = poses.shape[0]
        start = np.ascontiguousarray(angles_start, dtype=float).reshape(6)
        q, L = np.empty((n, 6)), np.empty((n, 6))
        reps = self.ffi.new("mg_vgt_report[]", max(n, 1))
        self.lib.mg_vgt_track(self.model, n, self._buf(poses), self._buf(start), self._buf(q), self._buf(L),
                              max_iter, tol, reps)
        return q, L, np.array([reps[i].status for i in range(n)])

    def forward(self, lengths, pose_start, angles_start, max_iter=30, tol=1e-11):
        """(pose, angles, report dict): the pose whose actuators have ``lengths``, near the start."""
        L = np.ascontiguousarray(lengths, dtype=float).reshape(6)
        T = np.array(pose_start, dtype=float).reshape(16)
        q = np.array(angles_start, dtype=float).reshape(6)
        self.lib.mg_vgt_forward(self.model, self._buf(L), self._buf(T), self._buf(q), max_iter, tol, self._rep)
        return T.reshape(4, 4), q, self._report(self._rep)

    def forward_path(self, lengths, pose_start, angles_start, substeps=8, max_iter=30, tol=1e-11):
        """(pose, angles, report dict): FK by continuation in the lengths from the start's own, so the
        answer stays on the start's assembly (mg_vgt_forward_path)."""
        L = np.ascontiguousarray(lengths, dtype=float).reshape(6)
        T = np.array(pose_start, dtype=float).reshape(16)
        q = np.array(angles_start, dtype=float).reshape(6)
        self.lib.mg_vgt_forward_path(self.model, self._buf(L), self._buf(T), self._buf(q), substeps, max_iter,
                                     tol, self._rep)
        return T.reshape(4, 4), q, self._report(self._rep)

    def polish(self, pose, angles, max_iter=6, tol=1e-13):
        """(angles, lengths, residual): Newton on (3) at one pose from each row of angles (n, 6), in C."""
        pose = np.ascontiguousarray(pose, dtype=float).reshape(16)
        q = np.array(angles, dtype=float, order="C").reshape(-1, 6)
        L = np.empty_like(q)
        r = np.empty(q.shape[0])
        if q.shape[0]:
            self.lib.mg_vgt_polish(self.model, self._buf(pose), q.shape[0], self._buf(q), self._buf(L),
                                   self._buf(r), max_iter, tol)
        return q, L, r

    def _report(self, rep):
        return {"status": rep.status, "message": self.STATUS.get(rep.status, str(rep.status)),
                "iterations": rep.iterations, "residual": rep.residual}
