"""Analytic inverse kinematics (placeholder until the IK module lands)."""
