"""vectorize"""
