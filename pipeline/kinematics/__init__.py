"""Stage 2: forward kinematics, vectorised over frames."""

from pipeline.kinematics.fk import Poses, forward_kinematics, motion_quats

__all__ = ["Poses", "forward_kinematics", "motion_quats"]
