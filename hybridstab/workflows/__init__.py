"""What a command does end to end: a run to file (``run``), batches, sweeps, baselines, design
reports from configs, and the paper's reproduction (``reproduce``)."""
