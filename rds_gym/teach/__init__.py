"""Teaching: incremental learning measured in what the teacher pays.

A teacher watches the arm run the learner's skill and takes over where it goes wrong; what it drives
the arm through while in control (a *segment*) is handed to the learner, which updates by its own
means. The suite measures the teacher's seconds and interventions until the skill is good enough,
beside the learner's update wall clock and environment samples.

- :mod:`rds_gym.teach.correction`: a taught path (a simulated teacher's segment or a person's stroke)
  becomes a :class:`~rds_gym.data.Demonstration`, or is refused with :class:`CorrectionError`.
- :mod:`rds_gym.teach.learners`: the learners and their update paths (:func:`make_learner`,
  :data:`LEARNERS`); an update is all or nothing.
- :mod:`rds_gym.teach.teacher`: the simulated teacher (deterministic given its seed).
- :mod:`rds_gym.teach.session`: the teaching protocol and its scores; ``rds-gym teach`` runs it.
"""

from rds_gym.teach.correction import MAX_CORRECTION_POINTS, CorrectionError, correction_from_path

__all__ = ["MAX_CORRECTION_POINTS", "CorrectionError", "correction_from_path"]
