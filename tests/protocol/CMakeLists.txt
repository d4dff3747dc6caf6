# protocol tests (issue 5)
