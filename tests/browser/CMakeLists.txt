# browser tests (issue 6)
