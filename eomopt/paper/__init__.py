"""The paper's argument checked against the model (Kim, Imran & Yi, IEEE Access 2020)."""
