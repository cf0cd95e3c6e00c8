"""Grammatical evolution: the BNF grammar (``bnf.lark``), the genome-to-phenotype mapper, the engine,
the recogniser of phenotypes, and Hypothesis strategies over genomes and phenotypes.

The engine knows nothing of robots: it evolves strings of a grammar against a fitness it is given.
It may import :mod:`abte_dsl.bt` (the palette that names a grammar's terminals) and the ground.
"""
