from rest_framework.pagination import PageNumberPagination


class StandardPagination(PageNumberPagination):
    """Every list is paginated; clients may ask for up to 1 000 rows a page (as many nodes as
    the largest configuration names)."""

    page_size = 50
    page_size_query_param = "page_size"
    max_page_size = 1000
