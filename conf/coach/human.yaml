# @package coaching.coach
# A person coaches at the browser console the run serves (its URL, with a token, is printed when a session waits):
# python -m rus_coach.train +schedule=every_10k coach=human [coaching.coach.port=8765 coaching.coach.timeout_s=600]
kind: human
