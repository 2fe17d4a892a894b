"""Motion generators: what produces motion and carries an internal state (a clock, a phase, ...).

``base`` -- the :class:`~rds_gym.generators.base.MotionGenerator` protocol and ``as_generator``;
``clock`` -- RDS's clock; ``rds`` -- RDS (paper Sec. II-III); ``gated`` -- rds-gym's gated variant;
``lmds`` -- LMDS (Table I's comparison); ``dmp`` -- a DMP; ``clfdm_rds`` -- CLF-DM with RDS on top
(Table III, case 3). Import each from its module (``from rds_gym.generators.rds import RDS``).
"""
