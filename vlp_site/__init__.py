"""The VLP platform's Django project package."""
