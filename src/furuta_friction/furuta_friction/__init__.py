"""furuta_friction: Friction models and estimators of the thesis, as pure-Python cores."""
