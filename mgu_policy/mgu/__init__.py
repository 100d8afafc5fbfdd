"""The MGU model family: view encoders, the gate, the GRU and heads, its losses and its config."""
