"""Design studies (each ``python -m optim.studies.NAME``): support stiffness of the sugar-mill
reducer's first stage (``support_stiffness``, study a, and its robust version ``robust_support``,
study e), the two-speed clutch μ (``clutch_friction``, study c)."""
