"""Serial arms (kind `serial`): LM inverse kinematics over the generated kinematics, the Toz 2017 ALO study, plots."""
