# The DS methods' settings on the bench, chosen on the tuning shapes (Trapezoid, Sine, Leaf_2) by
# `python -m rds_gym.experiments.ds_search run` (results/bench/tuning/ds_search.md; its rule is in the
# docstring of rds_gym.experiments.ds_search). Adopted by hand; tests/test_ds_search.py checks that this
# file is what the rule chooses on the committed search. Keyed by environment, as the learned agents'
# configs are. JointReshape's entry is the bench's DS agent there (Linear+RDS), chosen on that task's
# validation starts by `python -m rds_gym.experiments.ds_search run --env joint`
# (results/bench/tuning/ds_joint_search.md); any method not listed runs its registered settings
# (rds_gym.catalogue). gp: a regime of rds_gym.catalogue.GP_REGIMES; t_f_factor: t_f as that
# multiple of the latest training demonstration's end time; c_bar: mm/s (rad/s in JointReshape),
# the incremental threshold (it acts only when a demonstration is added, never in the first fit).
rds_gym/LasaDraw-v0:
  Linear+RDS: {gp: ml, t_f_factor: 1.2, c_bar: 20.0}
  SEDS+RDS: {gp: authors, t_f_factor: 1.0, c_bar: 20.0}
  Linear+LMDS: {gp: bounded, c_bar: 20.0}
  SEDS+LMDS: {gp: bounded, c_bar: 20.0}

rds_gym/JointReshape-v0:
  Linear+RDS: {gp: bounded, t_f_factor: 1.2, c_bar: 0.4}
