"""Files: result files, partial (resumable) result files, and the one atomic writer."""
