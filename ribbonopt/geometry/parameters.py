"""The parameters the plate-chain model is built over (and identification may fit)."""

__all__ = ["PARAMETER_NAMES"]

#: Order of the entries of the model's parameter input ``p``.
PARAMETER_NAMES = (
    "prestress_N",
    "bearing_stiffness_N_per_m",
    "mass_scale",
    "railing_stiffness_Nm_per_rad",
)
