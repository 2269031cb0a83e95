"""The paper's study: its humanoid (:mod:`.humanoid`) and the arm-workspace experiment (:mod:`.workspace`)."""
