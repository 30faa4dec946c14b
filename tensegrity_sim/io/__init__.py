"""Files and the terminal: atomic writes and output checks (``store``), progress bars
(``progress``).

The bottom layer of the plant side: it imports nothing of the package."""
