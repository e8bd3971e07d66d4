"""The columns of a sweep's table: one row per task."""

__all__ = ["ROW_FIELDS"]

ROW_FIELDS = (
    "index", "task_id", "model", "inverse", "goal", "output_names", "T", "harmonics", "s",
    "options", "success", "error_type", "error_message", "final_error", "continuous_error",
    "steps", "length", "area_signed", "area_lobes", "energy", "rollouts", "iterations",
    "seconds", "task_seconds", "lam", "worker",
)
"""The columns of a row, in table order (their Parquet types: :data:`dcji_pin.studies.sweep.store.SCHEMA`)."""
