"""spherify.controller: the singularity-aware QP velocity controller (no MuJoCo import)."""
