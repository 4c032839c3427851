# One named measurement, as text.
string key
string value
