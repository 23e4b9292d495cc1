"""Amortised design (docs/design.md): one placement policy pretrained across a family of problems
(:mod:`wormopt.design.pretrain`) designs a new problem in a few evaluations (:mod:`wormopt.design.policy_search`).

This package sits above ``wormopt.training`` and ``wormopt.search`` and imports both; nothing below imports it.
"""
