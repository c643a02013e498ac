"""roachevo.report: tables and figures from records."""
