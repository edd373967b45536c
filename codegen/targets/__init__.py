"""The code generators' targets, one package each (its printer, its backend), with the
templates of each in templates/<target>/; c_common and float_limits serve several."""
