"""Names of the student methods (kept free of heavy imports so ``--help`` stays fast)."""

METHODS = ("gad", "gad-sd", "dagger", "sd-motion", "sd-full", "dagger-style")
