# protocol library (issue 5)
