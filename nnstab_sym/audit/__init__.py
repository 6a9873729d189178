"""The audit: claims as data, the checkers that decide them, and the paper's printed equations.

``printed`` holds the paper's equations as printed (used only here); ``structural_claims`` and
``audit_claims`` state claims that name derived expressions; ``checkers`` turn claims into
verdicts; ``derivation`` runs a platform's derivation and audit; ``report`` renders them.
"""
