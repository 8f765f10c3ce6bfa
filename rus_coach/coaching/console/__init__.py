"""The coaching console: the web page a person coaches from (``coach=human``) and the server that serves it."""
