"""A lab study with people: the experimenter's console and the participant's procedure page (app.py, served by
``mixteam console STUDYDIR``: console_command.py), their logins (auth.py) and the task sessions the console runs
with the real launcher (sessions.py). The procedure, the questionnaires and the database are deploy.studies'."""
