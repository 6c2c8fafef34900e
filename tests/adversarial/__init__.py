"""The adversarial corpus: each case a hostile user tried, with the behaviour the tool must show
(refusal with exit 2 and one paragraph, no code run, nothing written or lost)."""
