"""Generic POMCP and Bayes-POMCP planners. Pure Python."""
