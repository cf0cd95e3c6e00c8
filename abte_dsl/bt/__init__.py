"""Behavior trees as files: the tree model, the node palette, BT.CPP v4 XML, splicing and drawing.

Everything here is about trees as data — reading, checking, writing, splicing and rendering them — and
nothing about ticking them (:mod:`abte_dsl.runtime`) or where they come from (:mod:`abte_dsl.ge`).
It may import only :mod:`abte_dsl.errors` and :mod:`abte_dsl.atomic`.
"""
