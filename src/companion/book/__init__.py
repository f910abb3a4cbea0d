"""The book's presentation: figures, tables, the paper-beside-ours table, the reference check and the command line; no cached stage may import it."""
