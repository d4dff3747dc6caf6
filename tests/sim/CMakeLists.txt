# embody-sim (issue 7)
