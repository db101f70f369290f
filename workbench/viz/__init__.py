"""Review sessions in rerun: recordings, datasets and closed-loop trials written as .rrd files."""
