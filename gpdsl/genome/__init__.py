"""Genotypes and their operators: sequences of op-codes and typed expression trees."""
