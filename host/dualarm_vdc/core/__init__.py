"""The compiled parts and the tables they read: where they are, the controller's bindings, the parameter table, the arm models, logs and metrics."""
