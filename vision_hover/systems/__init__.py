"""Systems: the blocks of a closed loop wired together and run on one clock (:mod:`.runner`)."""
