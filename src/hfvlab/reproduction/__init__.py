"""The paper's study: the runs to make, the verdict rules, Table I, the report's sections and its writer
(``hfvlab reproduce``)."""
