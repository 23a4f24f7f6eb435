"""The paper's claims checked against our datasets, the validation report, the reduced pitch
model."""
