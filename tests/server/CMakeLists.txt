# server tests (issue 5)
