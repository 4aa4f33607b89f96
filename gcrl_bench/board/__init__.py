"""The leaderboard: submissions, their validation and replay, and the board's pages."""
