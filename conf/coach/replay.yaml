# @package coaching.coach
# A replay of a coached run's corrections, session by session: coach=replay coaching.coach.path=RUN/corrections.jsonl
kind: replay
path: ???
