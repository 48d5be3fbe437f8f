"""The speed bench behind ``python -m sasi_zoo bench``: what runs (``subjects``), how it is timed and
counted (``measure``), the machine it ran on (``machine``) and the tables it writes (``report``)."""
