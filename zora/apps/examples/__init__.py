"""Small example models a user can read in a minute."""
