"""Names of the ASMC's DEBUG_VECT (250) telemetry: the vehicle sends them, ground stations plot them.

``ASMC_S`` sliding variable s (eq. 16), ``ASMC_KA`` adaptive gain diagonal Ka (eq. 25), ``ASMC_G`` Gibbs vector of
the attitude error (eq. 11), ``ASMC_TQ`` torque command (N m). Each name fits DEBUG_VECT's 10 characters. NaN for
the PD baseline, which has no s or Ka.
"""

NAMES = ("ASMC_S", "ASMC_KA", "ASMC_G", "ASMC_TQ")
