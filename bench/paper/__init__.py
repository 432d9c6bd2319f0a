"""The paper's evaluation (Wild et al., Section III): paths run, metrics, Tables I-IV,
Fig. 3-4 and the report folder."""
