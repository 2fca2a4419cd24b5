"""micropush: contact-rich microrobotic cell pushing under time-varying microfluidic flow."""

__version__ = "0.1.0"
