"""Teaching aids: what the book's chapters use beyond the library.

For readers of the book and its builders: the causal graph of chapter 2 (``causal``), the
mutual-information estimates of chapter 4 (``mi``), the exercises' switch (``exercises``), the
notebook pairs' check (``notebook_pairs``), the book's shared models (``book_runs``) and the
chapter card's reading and execution times (``chapter_times``).
"""
