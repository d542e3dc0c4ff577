"""The paper's Section 5 simulation study, ``hybridreg demo`` that runs it, and its HTML page."""
