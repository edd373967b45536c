"""The simulated world the estimators run in: what the machine's sensors are and do."""
