"""What a run leaves: the labelled dataset, its figures, the interactive explorer and films."""
