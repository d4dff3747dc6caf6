# embody-server (issue 5)
