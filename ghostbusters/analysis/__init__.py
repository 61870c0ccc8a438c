"""Analysis of played games: replaying records, smoothing and Viterbi, stationary distributions,
and the metrics that compare beliefs."""
